//! The monomials `y^β` and the kernel-derivative rows `W_r = Σ_m P_{r,m}(y) G_m` (docs/method.md §7).
//!
//! It exists because both the rows and the moments ([`crate::moments`]) are written in the
//! monomials: this stage names them (`p_xy`), emits each product once per module in two helper
//! functions ([`monomial_helpers`]: up to degree `k` for the rows, up to `2k` for the moments,
//! the second calling the first), and emits the `weights` method that stores the rows. It
//! imports [`crate::tokens`], [`crate::multi_index`] and [`crate::radial`].

use crate::multi_index;
use crate::radial::{self, IntPoly};
use crate::tokens::{comment, doc, float, int};
use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};

/// The axis letters, `x` first.
const AXES: [&str; 3] = ["x", "y", "z"];

/// The helper that computes the monomials of degree `2..=k`.
pub const MONOMIALS_TO_K: &str = "monomials_to_k";

/// The helper that computes the monomials of degree `2..=2k`.
pub const MONOMIALS_TO_2K: &str = "monomials_to_2k";

/// The variable holding `y^β`: `p_xy`; the coordinates are `p_x`, `p_y`, `p_z`.
pub fn mono(beta: &[u32]) -> Ident {
    format_ident!("p_{}", multi_index::ident(beta))
}

/// The coordinates `p_x, …` of dimension `d`.
pub fn coords(d: usize) -> Vec<Ident> {
    AXES.iter().take(d).map(|a| format_ident!("p_{}", a)).collect()
}

/// The variable holding the scaled radial value `G_m`: `g_1`.
pub fn radial_value(m: usize) -> Ident {
    format_ident!("g_{}", m)
}

fn row(r: &[u32]) -> Ident {
    format_ident!("w_{}", multi_index::ident(r))
}

/// The monomials of degrees `lo..=hi`, in docs/method.md §6 order.
fn of_degrees(d: usize, lo: u32, hi: u32) -> Vec<multi_index::MultiIndex> {
    (lo..=hi).flat_map(|n| multi_index::of_degree(d, n)).collect()
}

/// `let p_β = p_parent * p_axis;` for every `β` of degree `lo..=hi`: each monomial the product
/// of the one below it along its last non-zero axis and that axis's coordinate.
fn products(d: usize, lo: u32, hi: u32) -> TokenStream {
    let mut out = TokenStream::new();
    for beta in of_degrees(d, lo, hi) {
        let i = beta.iter().rposition(|&b| b > 0).expect("degree ≥ 2");
        let mut parent = beta.clone();
        parent[i] -= 1;
        let (name, parent, axis) = (mono(&beta), mono(&parent), format_ident!("p_{}", AXES[i]));
        out.extend(quote! { let #name = #parent * #axis; });
    }
    out
}

/// The helper functions of one module: `monomials_to_k` (degrees `2..=k`, when `k ≥ 2`) and
/// `monomials_to_2k` (degrees `2..=2k`, when `k ≥ 1`; it calls the first for the lower ones).
/// Each takes the coordinates (of any lane type) and returns its monomials in docs/method.md §6 order.
pub fn monomial_helpers(d: usize, k: u32) -> TokenStream {
    let coords = coords(d);
    let dl = int(d);
    let mut out = TokenStream::new();
    let low = of_degrees(d, 2, k);
    let low_names: Vec<_> = low.iter().map(|b| mono(b)).collect();
    let to_k = format_ident!("{}", MONOMIALS_TO_K);
    if k >= 2 {
        let docs = doc(&format!(
            "The monomials `y^β` with 2 ≤ |β| ≤ k = {k} (docs/method.md §6 order), each the product of a lower\n\
             one and one coordinate: what the kernel-derivative rows need."
        ));
        let body = products(d, 2, k);
        let n = int(low.len());
        out.extend(quote! {
            #docs
            #[inline(always)]
            fn #to_k<V: Lanes>([#(#coords),*]: [V; #dl]) -> [V; #n] {
                #body
                [#(#low_names),*]
            }
        });
    }
    if k >= 1 {
        let all: Vec<_> = of_degrees(d, 2, 2 * k).iter().map(|b| mono(b)).collect();
        let (lower, from) = if k >= 2 {
            (
                quote! {
                    let low = #to_k([#(#coords),*]);
                    let [#(#low_names),*] = low;
                },
                k + 1,
            )
        } else {
            (TokenStream::new(), 2)
        };
        let body = products(d, from, 2 * k);
        let docs = doc(&format!(
            "The monomials `y^β` with 2 ≤ |β| ≤ 2k = {} (docs/method.md §6 order), each the product of a lower\n\
             one and one coordinate: what the moments need.",
            2 * k
        ));
        let n = int(all.len());
        let to_2k = format_ident!("{}", MONOMIALS_TO_2K);
        out.extend(quote! {
            #docs
            #[inline(always)]
            fn #to_2k<V: Lanes>([#(#coords),*]: [V; #dl]) -> [V; #n] {
                #lower
                #body
                [#(#all),*]
            }
        });
    }
    out
}

/// `let monomials = monomials_to_…([p_x, …]); let [p_xx, …] = monomials;`: binds the monomials of degree `2..=max`
/// (`max` is `k` or `2k`) from the coordinates in scope; nothing when `max < 2`.
pub fn bind_monomials(d: usize, k: u32, max: u32) -> TokenStream {
    if max < 2 {
        return TokenStream::new();
    }
    let helper = match max {
        m if m == k => format_ident!("{}", MONOMIALS_TO_K),
        m if m == 2 * k => format_ident!("{}", MONOMIALS_TO_2K),
        _ => panic!("no monomial helper up to degree {max} for k = {k}"),
    };
    let names = of_degrees(d, 2, max).iter().map(|b| mono(b)).collect::<Vec<_>>();
    let coords = coords(d);
    quote! {
        let monomials = #helper([#(#coords),*]);
        let [#(#names),*] = monomials;
    }
}

/// `Σ c_β p_β` over the non-constant terms as an expression (parenthesised when it is a sum),
/// or `None` when there are none; the constant term is returned separately.
fn poly(p: &IntPoly) -> (Option<TokenStream>, i64) {
    let mut constant = 0;
    let mut terms = 0;
    let mut expr: Option<TokenStream> = None;
    for (beta, c) in p.ordered_terms() {
        if multi_index::degree(&beta) == 0 {
            constant = c;
            continue;
        }
        let name = mono(&beta);
        terms += 1;
        let term = if c == 1 {
            quote! { #name }
        } else {
            let c = float(c as f64);
            quote! { #name * #c }
        };
        expr = Some(match expr {
            None => term,
            Some(e) => quote! { #e + #term },
        });
    }
    if terms > 1 {
        expr = expr.map(|e| quote! { (#e) });
    }
    (expr, constant)
}

/// `W_r = Σ_m P_{r,m}(y) G_m` for every `|r| ≤ k` (docs/method.md §7 with the scaled radial values
/// `G_m` the source loaded).
fn rows(d: usize, k: u32) -> TokenStream {
    let mut out = comment("Kernel-derivative rows W_r = sum_m P_{r,m}(y) G_m (docs/method.md §7).");
    for entry in radial::table(d, k) {
        let mut sum: Option<TokenStream> = None;
        for (m, p) in entry.by_m.iter().enumerate() {
            if p.is_zero() {
                continue;
            }
            let g = radial_value(m);
            let (poly, constant) = poly(p);
            let scaled_const = match constant {
                0 => None,
                1 => Some(quote! { #g }),
                c => {
                    let c = float(c as f64);
                    Some(quote! { #g * #c })
                }
            };
            let term = match (poly, scaled_const) {
                (Some(poly), None) => quote! { #poly * #g },
                (Some(poly), Some(sc)) => quote! { #sc + #poly * #g },
                (None, Some(sc)) => sc,
                (None, None) => unreachable!("non-zero polynomial"),
            };
            sum = Some(match sum {
                None => term,
                Some(s) => quote! { #s + #term },
            });
        }
        let name = row(&entry.r);
        let sum = sum.expect("every row has a term");
        out.extend(quote! { let #name = #sum; });
    }
    out
}

/// The `weights` method of `Pair`: the rows `W` alone, stored row-major (plain SPH, stencils and
/// the amplification indicator need no matrix). It reads any `Source`: a filled batch, or the
/// fused pipeline's neighbours, whose kernel values it computes again.
pub fn weights(d: usize, k: u32, m: usize) -> TokenStream {
    let coords = coords(d);
    let gs: Vec<Ident> = (0..=k as usize).map(radial_value).collect();
    let loads = quote! { let ([#(#coords),*], [#(#gs),*]) = src.load::<I>(c); };
    let monomials = bind_monomials(d, k, k);
    let rows = rows(d, k);
    let mut store = TokenStream::new();
    for (ri, r) in multi_index::up_to(d, k).iter().enumerate() {
        let w = row(r);
        let ri = int(ri);
        store.extend(quote! { #w.store(&mut w[#ri * stride + c..]); });
    }
    let doc = doc(
        "Writes the kernel-derivative rows `W_r = Σ_m P_{r,m}(y) G_m` of every neighbour (row `r` at\n\
         `w[r * stride..]`, `stride = src.padded()`), for stencils, plain SPH and the amplification\n\
         indicator.",
    );
    let (dl, gl, m) = (int(d), int(k as usize + 1), int(m));
    quote! {
        #doc
        #[inline(always)]
        fn weights<I: Isa, S: Source<#dl, #gl>>(src: &S, w: &mut [f64]) {
            let stride = src.padded();
            debug_assert!(w.len() >= #m * stride);
            let mut c = 0;
            while c < stride {
                #loads
                #monomials
                #rows
                #store
                c += LANES;
            }
        }
    }
}
