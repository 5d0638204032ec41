//! Eight `f64` lanes per operation for the generated kernels, in the processor's own vector
//! registers, and the one place that decides which instruction set runs.
//!
//! The generated loops process [`LANES`] neighbours at a time through the [`Lanes`] trait. Each
//! instruction-set level ([`Isa`]) has its own file and lane type: one AVX-512 register
//! (`avx512.rs`), two AVX2 registers (`avx2.rs`), or a plain array for any other target
//! (`portable.rs`). Explicit vector types matter: with plain `[f64; 8]` arrays the compiler
//! splits the accumulators into scalars and reassembles them badly (measured 7× slower for the
//! moment loop). Sums over neighbours stay lane-wise until [`Lanes::sum`], which is why the loop
//! vectorises at all (a scalar floating-point reduction cannot be reordered by the compiler).
//!
//! # Tokens and the one dispatch
//!
//! Each level is a token type (pulp's habit): `Avx512`, `Avx2Fma` and [`Portable`]. The x86
//! tokens have a private field and one constructor, `try_new`, which returns `Some` only when
//! `is_x86_feature_detected!` found every feature the level is compiled for; a value of the type
//! is the proof of detection. The x86 tokens and lane types live in private modules: nothing
//! outside `simd/` can name them, so code outside reaches their lanes only as `S::V` inside
//! [`WithIsa::with`], which [`dispatch`] calls with a token it holds. The `unsafe` calls into the
//! `#[target_feature]` instances and the intrinsics in the lane types rest on that, as stated once
//! in each level's file.
//!
//! Every kernel that depends on the level is a [`WithIsa`] (generic over the level, monomorphised,
//! inlined into each level's `#[target_feature]` instance) run through [`dispatch`], which picks
//! the level from a choice made once per process; the kernel lists the levels it has instances
//! for ([`WithIsa::LEVELS`]) and gets the best of them not above the active level.
//!
//! # Forcing a level: `KSPH_ISA`
//!
//! The environment variable `KSPH_ISA` (`avx512`, `avx2` or `portable`), read once at the first
//! dispatch, caps the level: the process runs at the best level the processor has that is not
//! above the request, so a level the processor lacks is never reached (`KSPH_ISA=avx512` on an
//! AVX2 machine runs AVX2). Unset, empty or unrecognised, it is ignored and the best level runs;
//! the older `KSPH_NO_SIMD` (any value) means `portable` when `KSPH_ISA` is not set.
//! [`available`] and [`active`] (public as `ksph::isa`) tell tests and studies which levels exist
//! and which one runs.

use std::sync::OnceLock;

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;
mod lanes;
mod portable;

pub(crate) use lanes::{Isa, LANES, Lanes, Level, Levels, WithIsa};
pub(crate) use portable::{Portable, V};

/// Whether this processor has `level` (always, for `Portable`): the tokens' own check.
fn detected(level: Level) -> bool {
    match level {
        Level::Portable => true,
        #[cfg(target_arch = "x86_64")]
        Level::Avx2 => avx2::Avx2Fma::try_new().is_some(),
        #[cfg(target_arch = "x86_64")]
        Level::Avx512 => avx512::Avx512::try_new().is_some(),
        #[cfg(not(target_arch = "x86_64"))]
        _ => false,
    }
}

/// The tokens this process runs with: those of the active level and of every level below it
/// that the processor has.
#[derive(Clone, Copy, Debug)]
struct Tokens {
    active: Level,
    #[cfg(target_arch = "x86_64")]
    avx512: Option<avx512::Avx512>,
    #[cfg(target_arch = "x86_64")]
    avx2: Option<avx2::Avx2Fma>,
}

/// The level `KSPH_ISA` (or the older `KSPH_NO_SIMD`) asks for, if any.
fn requested() -> Option<Level> {
    match std::env::var("KSPH_ISA") {
        Ok(v) if !v.trim().is_empty() => Level::parse(&v),
        _ => std::env::var_os("KSPH_NO_SIMD").map(|_| Level::Portable),
    }
}

/// Chosen once per process: detection, capped by the request.
fn tokens() -> &'static Tokens {
    static TOKENS: OnceLock<Tokens> = OnceLock::new();
    TOKENS.get_or_init(|| {
        let cap = requested().unwrap_or(Level::Avx512);
        #[cfg(target_arch = "x86_64")]
        let avx512 = if cap >= Level::Avx512 {
            avx512::Avx512::try_new()
        } else {
            None
        };
        #[cfg(target_arch = "x86_64")]
        let avx2 = if cap >= Level::Avx2 {
            avx2::Avx2Fma::try_new()
        } else {
            None
        };
        #[cfg(target_arch = "x86_64")]
        let active = if avx512.is_some() {
            Level::Avx512
        } else if avx2.is_some() {
            Level::Avx2
        } else {
            Level::Portable
        };
        #[cfg(not(target_arch = "x86_64"))]
        let active = {
            let _ = cap;
            Level::Portable
        };
        Tokens {
            active,
            #[cfg(target_arch = "x86_64")]
            avx512,
            #[cfg(target_arch = "x86_64")]
            avx2,
        }
    })
}

/// Runs `w` at the best of its [`WithIsa::LEVELS`] not above the active level: the one place
/// that turns the process's choice of level into a call of a `#[target_feature]` instance.
#[inline(always)]
pub fn dispatch<W: WithIsa>(w: W) -> W::Output {
    let _tokens = tokens();
    #[cfg(target_arch = "x86_64")]
    {
        if W::LEVELS.avx512
            && let Some(t) = _tokens.avx512
        {
            return t.vectorize(w);
        }
        if W::LEVELS.avx2
            && let Some(t) = _tokens.avx2
        {
            return t.vectorize(w);
        }
    }
    Portable.vectorize(w)
}

/// The instruction-set levels this processor has, best first (`"avx512"`, `"avx2"`,
/// `"portable"`): the values `KSPH_ISA` can force.
pub fn available() -> Vec<&'static str> {
    Level::ALL
        .into_iter()
        .filter(|&l| detected(l))
        .map(Level::name)
        .collect()
}

/// The level this process runs the generated kernels at: the best available one, capped by
/// `KSPH_ISA` (read once).
pub fn active() -> &'static str {
    tokens().active.name()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every level the processor has computes what the portable lanes compute.
    #[test]
    fn vector_types_agree_with_the_portable_one() {
        let ops = Ops {
            a: [-8.9, -3.2, -0.7, 0.0, 0.3, 1.9, 4.2, 12.5],
            b: [0.5, -1.5, 2.0, -0.25, 3.0, 1.0, -4.0, 0.125],
        };
        let want = Portable.vectorize(ops);
        #[cfg(target_arch = "x86_64")]
        {
            if let Some(t) = avx2::Avx2Fma::try_new() {
                compare(&t.vectorize(ops), &want);
            }
            if let Some(t) = avx512::Avx512::try_new() {
                compare(&t.vectorize(ops), &want);
            }
        }
    }

    fn compare(got: &[[f64; LANES]; 6], want: &[[f64; LANES]; 6]) {
        for (g, w) in got.iter().zip(want) {
            for (x, y) in g.iter().zip(w) {
                assert!((x - y).abs() <= 4.0 * f64::EPSILON * y.abs().max(1.0), "{g:?} vs {w:?}");
            }
        }
    }

    #[derive(Clone, Copy)]
    struct Ops {
        a: [f64; LANES],
        b: [f64; LANES],
    }

    impl WithIsa for Ops {
        type Output = [[f64; LANES]; 6];
        #[inline(always)]
        fn with<S: Isa>(self, _: S) -> Self::Output {
            let (p, q) = (S::V::from_array(self.a), S::V::from_array(self.b));
            [
                S::fma(p, q, p).to_array(),
                p.select_lt(q, p, q).to_array(),
                p.abs().sqrt().to_array(),
                (p - 1.0).exp().to_array(),
                [p.sum(); LANES],
                compressed(p, q),
            ]
        }
    }

    /// The lanes of `p` below `q`, compressed, then their count in every remaining lane.
    #[inline(always)]
    fn compressed<L: Lanes>(p: L, q: L) -> [f64; LANES] {
        let mut d = [0.0; LANES];
        let k = p.compress_store(p.lt_mask(q), &mut d);
        d[k..].fill(k as f64);
        d
    }

    #[test]
    fn levels_parse_by_name_and_the_active_one_is_available() {
        for l in Level::ALL {
            assert_eq!(Level::parse(l.name()), Some(l));
        }
        assert_eq!(Level::parse("sse9"), None);
        assert!(available().contains(&active()), "{} not in {:?}", active(), available());
        assert_eq!(available().last(), Some(&"portable"));
    }

    #[test]
    fn compress_keeps_the_marked_lanes_in_order() {
        let a = V(std::array::from_fn(|i| 10.0 + i as f64));
        let bound = V([11.0, 0.0, 13.0, f64::NAN, 100.0, 0.0, 0.0, 18.0]);
        let mask = a.lt_mask(bound);
        assert_eq!(
            mask, 0b1001_0101,
            "10 < 11, 12 < 13, 14 < 100, 17 < 18; NaN compares false"
        );
        let mut dst = [-1.0; LANES + 2];
        assert_eq!(a.compress_store(mask, &mut dst), 4);
        assert_eq!(&dst[..4], &[10.0, 12.0, 14.0, 17.0]);
        assert_eq!(dst[LANES..], [-1.0, -1.0], "nothing written past LANES");
        assert_eq!(a.compress_store(0, &mut dst), 0);
        assert_eq!(a.compress_store(u8::MAX, &mut dst), LANES);
        assert_eq!(&dst[..LANES], &a.0);
    }

    #[test]
    fn arithmetic_is_lanewise() {
        let a = V(std::array::from_fn(|i| i as f64));
        let b = V::splat(2.0);
        assert_eq!((a * b + a - b).0[3], 3.0 * 2.0 + 3.0 - 2.0);
        assert_eq!((a * 0.5).0[4], 2.0);
        assert_eq!(a.sum(), 28.0);
        assert_eq!((-a).0[1], -1.0);
        assert_eq!(
            a.select_in(2.0, 5.0, V::splat(1.0), V::ZERO).0,
            [0.0, 0.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0]
        );
    }

    #[test]
    fn exp_matches_the_standard_library_to_two_ulps() {
        let mut worst = 0.0f64;
        for i in 0..=200_000 {
            let x = -708.0 + 1417.0 * (i as f64 / 200_000.0);
            let got = V::splat(x).exp().0[0];
            let want = x.exp();
            worst = worst.max(((got - want) / want).abs() / f64::EPSILON);
        }
        assert!(worst <= 2.0, "worst relative error {worst} ulp");
        assert_eq!(V::splat(0.0).exp().0[0], 1.0);
        let clamped = V::splat(-800.0).exp().0[0];
        assert!(
            (clamped / (-708.0f64).exp() - 1.0).abs() < 4.0 * f64::EPSILON,
            "{clamped}"
        );
    }
}
