//! The unrolled LU factorisation with partial pivoting and its solve, for `M` unknowns.
//!
//! It exists because this code depends on `M` alone: pairs with as many unknowns (d1k2 and d2k1
//! have 3; d2k3 and d3k2 have 10) share one copy, emitted once into `pairs.rs` by
//! [`crate::dispatch`] as the private module `lu_{M}` ([`codelets`]), and each pair's `Pair`
//! implementation forwards to it ([`methods`]). It imports only [`crate::tokens`].

use crate::tokens::{comment, doc, int};
use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};

/// The module of `pairs.rs` that holds the codelets for `m` unknowns: `lu_6`.
pub fn module_ident(m: usize) -> Ident {
    format_ident!("lu_{}", m)
}

/// Unrolled LU factorisation with partial pivoting (`P A = L U`, unit `L` below the diagonal).
fn factor(m: usize) -> TokenStream {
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
            body.extend(quote! { let inv = 1.0 / a[#c][#c]; });
            for row in col + 1..m {
                let row = int(row);
                body.extend(quote! { a[#row][#c] *= inv; });
                for j in col + 1..m {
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

/// Forward and backward substitution with the factors of [`factor`].
fn solve(m: usize) -> TokenStream {
    let mut body = comment("Apply the row swaps, then L (unit diagonal), then U.");
    for i in 0..m.saturating_sub(1) {
        let i = int(i);
        body.extend(quote! { x.swap(#i, piv[#i]); });
    }
    for i in 1..m {
        for j in 0..i {
            let (i, j) = (int(i), int(j));
            body.extend(quote! { x[#i] -= lu[#i][#j] * x[#j]; });
        }
    }
    for i in (0..m).rev() {
        for j in i + 1..m {
            let (i, j) = (int(i), int(j));
            body.extend(quote! { x[#i] -= lu[#i][#j] * x[#j]; });
        }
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

/// The contents of module `lu_{m}`: the free functions `lu_factor` and `lu_solve`.
pub fn codelets(m: usize) -> TokenStream {
    let mut out = factor(m);
    out.extend(solve(m));
    out
}

/// The `lu_factor` and `lu_solve` methods of a pair's `Pair` implementation, forwarding to the
/// shared `super::lu_{m}` (the pair modules are children of the module that includes
/// `pairs.rs`).
pub fn methods(m: usize) -> TokenStream {
    let module = module_ident(m);
    let factor_doc = doc(&format!(
        "The LU factorisation shared by every pair with {m} unknowns (`lu_{m}` in `pairs.rs`)."
    ));
    let solve_doc = doc(&format!(
        "The solve shared by every pair with {m} unknowns (`lu_{m}` in `pairs.rs`)."
    ));
    let m = int(m);
    quote! {
        #factor_doc
        #[inline(always)]
        fn lu_factor(a: &mut [[f64; #m]; #m], piv: &mut [usize; #m]) -> bool {
            super::#module::lu_factor(a, piv)
        }

        #solve_doc
        #[inline(always)]
        fn lu_solve(lu: &[[f64; #m]; #m], piv: &[usize; #m], x: &mut [f64; #m]) {
            super::#module::lu_solve(lu, piv, x)
        }
    }
}
