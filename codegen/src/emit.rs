//! Emits one `(d, k)` module: the unrolled assembly of `Â` and of the kernel-derivative rows
//! `W`, and the unrolled LU factorisation and solve (METHOD.md §3–§4).
//!
//! Code is built as `proc_macro2` token streams, validated with `syn`, formatted with
//! `prettyplease`. Comments cannot travel through a token stream, so the emitter marks them with
//! `__comment("…");` statements that [`crate::format`] turns into `//` lines after formatting.

use crate::multi_index;
use crate::radial::{self, IntPoly};
use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

/// Operation counts of the generated code, for the module header (FFTW's habit).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OpCount {
    pub mul: usize,
    pub add: usize,
    pub div: usize,
}

impl OpCount {
    pub fn flops(&self) -> usize {
        self.mul + self.add + self.div
    }
}

impl std::ops::AddAssign for OpCount {
    fn add_assign(&mut self, o: Self) {
        self.mul += o.mul;
        self.add += o.add;
        self.div += o.div;
    }
}

/// Everything the header and the dispatch table need to know about one emitted pair.
#[derive(Clone, Debug)]
pub struct PairInfo {
    pub d: usize,
    pub k: u32,
    pub m: usize,
    /// Per neighbour, for one field: the proportional-moment loop (Gaussian, one `h`).
    pub proportional: OpCount,
    /// Per target: forming `Â` and `b̂` from the proportional moments.
    pub proportional_entries: OpCount,
    /// Per neighbour, for one field: the general-moment loop.
    pub general: OpCount,
    /// Per target: forming `Â` and `b̂` from the general moments.
    pub general_entries: OpCount,
    /// Number of moments accumulated by the two loops (`S` then `T` per field).
    pub moments: [(usize, usize); 2],
    /// Once per target: LU factorisation.
    pub factor: OpCount,
    /// Once per right-hand side: forward and backward substitution.
    pub solve: OpCount,
    pub code: TokenStream,
}

pub fn module_name(d: usize, k: u32) -> String {
    format!("d{d}_k{k}")
}

pub(crate) fn comment(text: &str) -> TokenStream {
    quote! { __comment(#text); }
}

fn mono_ident(beta: &[u32]) -> proc_macro2::Ident {
    format_ident!("p_{}", multi_index::ident(beta))
}

fn row_ident(r: &[u32]) -> proc_macro2::Ident {
    format_ident!("w_{}", multi_index::ident(r))
}

pub(crate) fn float(v: f64) -> Literal {
    Literal::f64_unsuffixed(v)
}

pub(crate) fn int(v: usize) -> Literal {
    Literal::usize_unsuffixed(v)
}

/// A multi-line doc comment as one `#[doc]` attribute per line, so that it prints as `///`.
pub fn doc(text: &str) -> TokenStream {
    text.lines()
        .map(|l| {
            let l = format!(" {l}");
            quote! { #[doc = #l] }
        })
        .collect()
}

/// `Σ c_β p_β` over the non-constant terms as an expression (parenthesised when it is a sum),
/// or `None` when there are none; the constant term is returned separately.
fn emit_poly(p: &IntPoly, ops: &mut OpCount) -> (Option<TokenStream>, i64) {
    let mut constant = 0;
    let mut terms = 0;
    let mut expr: Option<TokenStream> = None;
    for (beta, c) in p.ordered_terms() {
        if multi_index::degree(&beta) == 0 {
            constant = c;
            continue;
        }
        let name = mono_ident(&beta);
        terms += 1;
        let term = if c == 1 {
            quote! { #name }
        } else {
            ops.mul += 1;
            let c = float(c as f64);
            quote! { #name * #c }
        };
        expr = Some(match expr {
            None => term,
            Some(e) => {
                ops.add += 1;
                quote! { #e + #term }
            }
        });
    }
    if terms > 1 {
        expr = expr.map(|e| quote! { (#e) });
    }
    (expr, constant)
}

/// `W_r = Σ_m P_{r,m}(y) G_m` for every `|r| ≤ k` (METHOD.md §7 with the scaled radial values
/// `G_m` of the batch).
fn emit_rows(d: usize, k: u32, ops: &mut OpCount) -> TokenStream {
    let mut out = comment("Kernel-derivative rows W_r = sum_m P_{r,m}(y) G_m (METHOD.md section 7).");
    for m in 0..=k as usize {
        let g = format_ident!("g_{}", m);
        let m = int(m);
        out.extend(quote! { let #g = I::V::load(&batch.g[#m][c..]); });
    }
    for entry in radial::table(d, k) {
        let mut sum: Option<TokenStream> = None;
        for (m, p) in entry.by_m.iter().enumerate() {
            if p.is_zero() {
                continue;
            }
            let g = format_ident!("g_{}", m);
            let (poly, constant) = emit_poly(p, ops);
            let scaled_const = match constant {
                0 => None,
                1 => Some(quote! { #g }),
                c => {
                    ops.mul += 1;
                    let c = float(c as f64);
                    Some(quote! { #g * #c })
                }
            };
            let term = match (poly, scaled_const) {
                (Some(poly), None) => {
                    ops.mul += 1;
                    quote! { #poly * #g }
                }
                (Some(poly), Some(sc)) => {
                    ops.mul += 1;
                    ops.add += 1;
                    quote! { #sc + #poly * #g }
                }
                (None, Some(sc)) => sc,
                (None, None) => unreachable!("non-zero polynomial"),
            };
            sum = Some(match sum {
                None => term,
                Some(s) => {
                    ops.add += 1;
                    quote! { #s + #term }
                }
            });
        }
        let name = row_ident(&entry.r);
        let sum = sum.expect("every row has a term");
        out.extend(quote! { let #name = #sum; });
    }
    out
}

/// The rows `W` alone (plain SPH needs no matrix).
fn emit_weights(d: usize, k: u32, m: usize) -> TokenStream {
    let mut ignored = OpCount::default();
    let monomials = crate::moments::emit_monomials(d, k, &mut ignored, true);
    let rows = emit_rows(d, k, &mut ignored);
    let mut store = TokenStream::new();
    for (ri, r) in multi_index::up_to(d, k).iter().enumerate() {
        let w = row_ident(r);
        let ri = int(ri);
        store.extend(quote! { #w.store(&mut w[#ri * stride + c..]); });
    }
    let doc = doc(
        "Writes the kernel-derivative rows `W_r = Σ_m P_{r,m}(y) G_m` of every neighbour (row `r` at\n\
         `w[r * stride..]`), for stencils and plain SPH.",
    );
    let m = int(m);
    quote! {
        #doc
        #[inline(always)]
        pub fn weights<I: Isa>(batch: &Batch, w: &mut [f64]) {
            let stride = batch.padded();
            debug_assert!(w.len() >= #m * stride);
            let mut c = 0;
            while c < stride {
                #monomials
                #rows
                #store
                c += LANES;
            }
        }
    }
}

/// Unrolled LU factorisation with partial pivoting (`P A = L U`, unit `L` below the diagonal).
fn emit_lu_factor(m: usize, ops: &mut OpCount) -> TokenStream {
    let mut body = TokenStream::new();
    for col in 0..m {
        body.extend(comment(&format!(
            "Column {col}: choose the pivot, swap it up, eliminate below it."
        )));
        let c = int(col);
        if col + 1 < m {
            body.extend(quote! {
                let mut p = #c;
                let mut big = a[#c][#c].abs();
            });
            for row in col + 1..m {
                let row = int(row);
                body.extend(quote! {
                    if a[#row][#c].abs() > big {
                        p = #row;
                        big = a[#row][#c].abs();
                    }
                });
            }
            body.extend(quote! {
                piv[#c] = p;
                a.swap(#c, p);
            });
        } else {
            body.extend(quote! {
                let big = a[#c][#c].abs();
                piv[#c] = #c;
            });
        }
        body.extend(comment("A zero or NaN pivot means the system cannot be solved."));
        body.extend(quote! {
            if !(big > 0.0) {
                return false;
            }
        });
        if col + 1 < m {
            ops.div += 1;
            body.extend(quote! { let inv = 1.0 / a[#c][#c]; });
            for row in col + 1..m {
                ops.mul += 1;
                let row = int(row);
                body.extend(quote! { a[#row][#c] *= inv; });
                for j in col + 1..m {
                    ops.mul += 1;
                    ops.add += 1;
                    let j = int(j);
                    body.extend(quote! { a[#row][#j] -= a[#row][#c] * a[#c][#j]; });
                }
            }
        }
    }
    let doc = doc(&format!(
        "LU factorisation of the {m}×{m} matrix with partial pivoting, in place: `P A = L U`.\n\
         Row `i` was swapped with row `piv[i]` at step `i`. Returns `false` on a zero or NaN pivot."
    ));
    let m = int(m);
    quote! {
        #doc
        #[inline(always)]
        pub fn lu_factor(a: &mut [[f64; #m]; #m], piv: &mut [usize; #m]) -> bool {
            #body
            true
        }
    }
}

/// Forward and backward substitution with the factors of [`emit_lu_factor`].
fn emit_lu_solve(m: usize, ops: &mut OpCount) -> TokenStream {
    let mut body = comment("Apply the row swaps, then L (unit diagonal), then U.");
    for i in 0..m.saturating_sub(1) {
        let i = int(i);
        body.extend(quote! { x.swap(#i, piv[#i]); });
    }
    for i in 1..m {
        for j in 0..i {
            ops.mul += 1;
            ops.add += 1;
            let (i, j) = (int(i), int(j));
            body.extend(quote! { x[#i] -= lu[#i][#j] * x[#j]; });
        }
    }
    for i in (0..m).rev() {
        for j in i + 1..m {
            ops.mul += 1;
            ops.add += 1;
            let (i, j) = (int(i), int(j));
            body.extend(quote! { x[#i] -= lu[#i][#j] * x[#j]; });
        }
        ops.div += 1;
        let i = int(i);
        body.extend(quote! { x[#i] /= lu[#i][#i]; });
    }
    let doc = doc("Solves `A x = b` in place (`x` holds `b` on entry) with the factors of [`lu_factor`].");
    let m = int(m);
    quote! {
        #doc
        #[inline(always)]
        pub fn lu_solve(lu: &[[f64; #m]; #m], piv: &[usize; #m], x: &mut [f64; #m]) {
            #body
        }
    }
}

/// The whole module for one pair.
pub fn pair(d: usize, k: u32) -> PairInfo {
    let m = multi_index::count(d, k);
    let g = k as usize + 1;
    let (mut factor, mut solve) = Default::default();
    let prop_plan = crate::moments::Plan::new(d, k, true);
    let gen_plan = crate::moments::Plan::new(d, k, false);
    let (assemble_proportional, proportional, proportional_entries) = crate::moments::emit(&prop_plan, m);
    let (assemble_general, general, general_entries) = crate::moments::emit(&gen_plan, m);
    let moments = [
        (prop_plan.s.len(), prop_plan.t.len()),
        (gen_plan.s.len(), gen_plan.t.len()),
    ];
    let (tp, tg) = (int(prop_plan.t.len()), int(gen_plan.t.len()));
    let weights = emit_weights(d, k, m);
    let lu_factor = emit_lu_factor(m, &mut factor);
    let lu_solve = emit_lu_solve(m, &mut solve);
    let alphas = multi_index::up_to(d, k);
    let indices = alphas.iter().map(|a| {
        let mut e = [0u8; 3];
        for (slot, &v) in e.iter_mut().zip(a) {
            *slot = v as u8;
        }
        let [ex, ey, ez] = e.map(Literal::u8_unsuffixed);
        quote! { [#ex, #ey, #ez] }
    });
    let header_doc = doc(&format!(
        "Generated kernels for d = {d}, k = {k}: {m} unknowns, {g} radial functions per neighbour."
    ));
    let (dl, gl, ml) = (int(d), int(g), int(m));
    let code = quote! {
        use crate::solve::batch::Batch;
        use crate::solve::generated::{Pair, Source};
        use crate::simd::{Isa, LANES, Lanes};

        /// Marks a comment of the generator's; compiled away.
        #[inline(always)]
        fn __comment(_: &str) {}

        #header_doc
        pub struct Generated;

        /// Multi-indices of the unknowns, METHOD.md §6 order.
        pub const MULTI_INDICES: [[u8; 3]; #ml] = [#(#indices),*];

        #assemble_proportional
        #assemble_general
        #weights
        #lu_factor
        #lu_solve

        impl Pair<#dl, #gl, #ml> for Generated {
            const MULTI_INDICES: [[u8; 3]; #ml] = MULTI_INDICES;
            const T_PROPORTIONAL: usize = #tp;
            const T_GENERAL: usize = #tg;

            #[inline(always)]
            fn assemble_proportional<I: Isa, S: Source<#dl, #gl>>(
                src: &S,
                ratios: &[f64; #gl],
                a: &mut [[f64; #ml]; #ml],
                b: &mut [[f64; #ml]],
                t: &mut [[f64; LANES]],
            ) {
                assemble_proportional::<I, S>(src, ratios, a, b, t)
            }

            #[inline(always)]
            fn assemble_general<I: Isa, S: Source<#dl, #gl>>(src: &S, a: &mut [[f64; #ml]; #ml], b: &mut [[f64; #ml]], t: &mut [[f64; LANES]]) {
                assemble_general::<I, S>(src, a, b, t)
            }

            #[inline(always)]
            fn weights<I: Isa>(batch: &Batch, w: &mut [f64]) {
                weights::<I>(batch, w)
            }

            #[inline(always)]
            fn lu_factor(a: &mut [[f64; #ml]; #ml], piv: &mut [usize; #ml]) -> bool {
                lu_factor(a, piv)
            }

            #[inline(always)]
            fn lu_solve(lu: &[[f64; #ml]; #ml], piv: &[usize; #ml], x: &mut [f64; #ml]) {
                lu_solve(lu, piv, x)
            }
        }
    };
    PairInfo {
        d,
        k,
        m,
        proportional,
        proportional_entries,
        general,
        general_entries,
        moments,
        factor,
        solve,
        code,
    }
}
