//! Assembly of `Â` and `b̂` through moments (the structure of docs/method.md §3's matrix).
//!
//! Every entry `Â_{rα} = Σ_j W_{rj} y_j^α / α!` with `W_{rj} = Σ_m P_{r,m}(y_j) G_{m,j}` is a
//! fixed integer combination of the moments `S_{m,γ} = Σ_j G_{m,j} y_j^γ` (`γ = α + β`, `β` a
//! monomial of `P_{r,m}`), and `b̂_r` of `T_{m,β} = Σ_j G_{m,j} f_j y_j^β`. There are far fewer
//! distinct moments than entries (28 against 36 for d = 2, k = 2; 61 against 100 for d = 3,
//! k = 2), so the loop over neighbours accumulates moments and the entries are formed once per
//! target. When the radial functions are proportional, `G_m = c_m G_0` (the Gaussian with one `h`
//! per target: `c_m = (−2)^m`), only `S_γ = Σ_j G_0 y^γ` for `|γ| ≤ 2k` are needed (15 and 35).
//!
//! This stage exists to plan which moments a pair needs ([`Plan`]) and to emit the two assembly
//! methods of `Pair` from the plan ([`assemble`]). It imports [`crate::tokens`],
//! [`crate::multi_index`], [`crate::radial`] and [`crate::rows`] (the monomials).

use crate::multi_index::{self, MultiIndex};
use crate::radial;
use crate::rows::{self, mono, radial_value};
use crate::tokens::{comment, doc, float, int};
use proc_macro2::TokenStream;
use quote::{format_ident, quote};
use std::collections::BTreeMap;

fn add(a: &[u32], b: &[u32]) -> MultiIndex {
    a.iter().zip(b).map(|(x, y)| x + y).collect()
}

/// Which moments a pair needs, for one of the two variants.
pub struct Plan {
    /// The dimension.
    pub d: usize,
    /// The order.
    pub k: u32,
    /// `(m, γ)` for the general variant, `(0, γ)` for the proportional one.
    pub s: Vec<(usize, MultiIndex)>,
    /// `(m, β)` of the right-hand-side moments.
    pub t: Vec<(usize, MultiIndex)>,
    /// Whether this is the proportional variant (`G_m = ratios[m] G_0`).
    pub proportional: bool,
}

impl Plan {
    /// The moments of the proportional (`proportional = true`) or the general variant, each list
    /// ordered by `m`, then degree, then docs/method.md §6 order.
    pub fn new(d: usize, k: u32, proportional: bool) -> Plan {
        let table = radial::table(d, k);
        let alphas = multi_index::up_to(d, k);
        let (s, t);
        if proportional {
            s = multi_index::up_to(d, 2 * k).into_iter().map(|g| (0, g)).collect();
            t = alphas.iter().cloned().map(|b| (0, b)).collect();
        } else {
            let mut seen_s = std::collections::BTreeSet::new();
            let mut seen_t = std::collections::BTreeSet::new();
            for entry in &table {
                for (m, p) in entry.by_m.iter().enumerate() {
                    for beta in p.terms.keys() {
                        seen_t.insert((m, beta.clone()));
                        for alpha in &alphas {
                            seen_s.insert((m, add(alpha, beta)));
                        }
                    }
                }
            }
            let order = |(m, g): &(usize, MultiIndex)| (*m, multi_index::degree(g), std::cmp::Reverse(g.clone()));
            let mut ss: Vec<_> = seen_s.into_iter().collect();
            ss.sort_by_key(order);
            let mut tt: Vec<_> = seen_t.into_iter().collect();
            tt.sort_by_key(order);
            (s, t) = (ss, tt);
        }
        Plan {
            d,
            k,
            s,
            t,
            proportional,
        }
    }

    /// Highest monomial degree the loop needs.
    fn max_degree(&self) -> u32 {
        self.s.iter().map(|(_, g)| multi_index::degree(g)).max().unwrap_or(0)
    }

    fn s_ident(&self, m: usize, g: &[u32]) -> proc_macro2::Ident {
        if self.proportional {
            format_ident!("s_{}", multi_index::ident(g))
        } else {
            format_ident!("s{}_{}", m, multi_index::ident(g))
        }
    }
}

/// `acc + g · p_γ` (or `acc + g` for `γ = 0`), fused where the ISA allows.
fn accumulate(acc: TokenStream, g: &TokenStream, gamma: &[u32]) -> TokenStream {
    if multi_index::degree(gamma) == 0 {
        quote! { #acc = #acc + #g; }
    } else {
        let p = mono(gamma);
        quote! { #acc = I::fma(#g, #p, #acc); }
    }
}

/// `Σ_m c_m Σ_β coef · X(m, α + β)` as an expression over scalar moment names.
fn combination(
    plan: &Plan,
    terms: &BTreeMap<usize, Vec<(MultiIndex, i64)>>,
    name: impl Fn(usize, &[u32]) -> TokenStream,
) -> TokenStream {
    let mut sum: Option<TokenStream> = None;
    for (&m, list) in terms {
        let mut inner: Option<TokenStream> = None;
        for (g, coef) in list {
            let x = name(m, g);
            let term = if *coef == 1 {
                x
            } else {
                let c = float(*coef as f64);
                quote! { #x * #c }
            };
            inner = Some(match inner {
                None => term,
                Some(i) => quote! { #i + #term },
            });
        }
        let inner = inner.expect("non-empty");
        let term = if plan.proportional {
            let mi = int(m);
            if list.len() > 1 {
                quote! { ratios[#mi] * (#inner) }
            } else {
                quote! { ratios[#mi] * #inner }
            }
        } else {
            inner
        };
        sum = Some(match sum {
            None => term,
            Some(s) => quote! { #s + #term },
        });
    }
    sum.unwrap_or_else(|| quote! { 0.0 })
}

/// The `assemble_proportional` or `assemble_general` method of `Pair`: the moment-based
/// assembly of the plan's variant, for `m_unknowns` unknowns.
pub fn assemble(plan: &Plan, m_unknowns: usize) -> TokenStream {
    let (d, k) = (plan.d, plan.k);
    let g_count = k as usize + 1;
    let alphas = multi_index::up_to(d, k);
    let table = radial::table(d, k);
    let nt = plan.t.len();

    let monomials = rows::bind_monomials(d, k, plan.max_degree());
    let mut init = TokenStream::new();
    let mut body = comment(if plan.proportional {
        "S_gamma += G_0 y^gamma: every G_m is ratios[m] G_0."
    } else {
        "S_{m,gamma} += G_m y^gamma."
    });
    let mut finish = TokenStream::new();
    let coords = rows::coords(d);
    let gs: Vec<_> = (0..g_count).map(radial_value).collect();
    let loads = quote! { let ([#(#coords),*], [#(#gs),*]) = src.load::<I>(c); };
    for (m, gamma) in &plan.s {
        let s = plan.s_ident(*m, gamma);
        let g = radial_value(*m);
        init.extend(quote! { let mut #s = I::V::ZERO; });
        body.extend(accumulate(quote! { #s }, &quote! { #g }, gamma));
        finish.extend(quote! { let #s = #s.sum(); });
    }
    // Right-hand sides: T_{m,β} += (G_m f) y^β for each field.
    let mut field_body = TokenStream::new();
    let t_ms: std::collections::BTreeSet<usize> = plan.t.iter().map(|(m, _)| *m).collect();
    for &m in &t_ms {
        let g = radial_value(m);
        let v = format_ident!("v_{}", m);
        field_body.extend(quote! { let #v = #g * f; });
    }
    // The field's accumulators live in `t` between chunks; in registers within one.
    let mut t_in = TokenStream::new();
    let mut t_out = TokenStream::new();
    for (i, (m, beta)) in plan.t.iter().enumerate() {
        let v = format_ident!("v_{}", m);
        let acc = format_ident!("t{}_{}", m, multi_index::ident(beta));
        let i = int(i);
        t_in.extend(quote! { let mut #acc = I::V::from_array(tf[#i]); });
        field_body.extend(accumulate(quote! { #acc }, &quote! { #v }, beta));
        t_out.extend(quote! { tf[#i] = #acc.to_array(); });
    }
    let mut t_loads = TokenStream::new();
    for (i, (m, beta)) in plan.t.iter().enumerate() {
        let name = format_ident!("t{}_{}", m, multi_index::ident(beta));
        let i = int(i);
        t_loads.extend(quote! { let #name = I::V::from_array(tf[#i]).sum(); });
    }

    // Entries of Â and b̂ from the moments.
    let mut entries = comment("A_{r alpha} = (1/alpha!) sum_m [ratio_m] sum_beta P_{r,m,beta} S_{m, alpha + beta}.");
    let mut rhs = TokenStream::new();
    for (ri, entry) in table.iter().enumerate() {
        let by_m: BTreeMap<usize, Vec<(MultiIndex, i64)>> = entry
            .by_m
            .iter()
            .enumerate()
            .filter(|(_, p)| !p.is_zero())
            .map(|(m, p)| (m, p.ordered_terms()))
            .collect();
        let ril = int(ri);
        for (ai, alpha) in alphas.iter().enumerate() {
            let shifted: BTreeMap<usize, Vec<(MultiIndex, i64)>> = by_m
                .iter()
                .map(|(&m, list)| (m, list.iter().map(|(b, c)| (add(alpha, b), *c)).collect()))
                .collect();
            let expr = combination(plan, &shifted, |m, g| {
                let s = plan.s_ident(m, g);
                quote! { #s }
            });
            let ail = int(ai);
            let fact = multi_index::factorial(alpha);
            entries.extend(if fact == 1 {
                quote! { a[#ril][#ail] = #expr; }
            } else {
                let f = float(fact as f64);
                quote! { a[#ril][#ail] = (#expr) / #f; }
            });
        }
        let expr = combination(plan, &by_m, |m, b| {
            let name = format_ident!("t{}_{}", if plan.proportional { 0 } else { m }, multi_index::ident(b));
            quote! { #name }
        });
        rhs.extend(quote! { bf[#ril] = #expr; });
    }

    let (name, what) = if plan.proportional {
        (
            format_ident!("assemble_proportional"),
            "`S_γ = Σ_j G_0 y^γ` (|γ| ≤ 2k) and `T_β = Σ_j G_0 f_j y^β` (|β| ≤ k); valid when every `G_m = ratios[m] G_0` (the Gaussian with one `h` per target)",
        )
    } else {
        (
            format_ident!("assemble_general"),
            "`S_{m,γ} = Σ_j G_m y^γ` and `T_{m,β} = Σ_j G_m f_j y^β`, for any radial functions",
        )
    };
    let docs = doc(&format!(
        "`Â` ({m_unknowns}×{m_unknowns}) and, for each field `f` of the source, `b̂` into `b[f]`, from the moments\n\
         {what}.\n\
         `t` holds `{nt}` lane accumulators per field between chunks. Padding lanes carry `G = 0`."
    ));
    let ml = int(m_unknowns);
    let gl = int(g_count);
    let dl = int(d);
    let ntl = int(nt);
    let ratios_param = if plan.proportional {
        quote! { ratios: &[f64; #gl], }
    } else {
        quote! {}
    };
    quote! {
        #docs
        #[inline(always)]
        fn #name<I: Isa, S: Source<#dl, #gl>>(src: &S, #ratios_param a: &mut [[f64; #ml]; #ml], b: &mut [[f64; #ml]], t: &mut [[f64; LANES]]) {
            let stride = src.padded();
            let nf = b.len();
            let t = &mut t[..nf * #ntl];
            t.fill([0.0; LANES]);
            #init
            let mut c = 0;
            while c < stride {
                #loads
                #monomials
                #body
                for (fi, tf) in t.chunks_exact_mut(#ntl).enumerate() {
                    let f = src.field::<I>(fi, c);
                    #t_in
                    #field_body
                    #t_out
                }
                c += LANES;
            }
            #finish
            #entries
            for (bf, tf) in b.iter_mut().zip(t.chunks_exact(#ntl)) {
                #t_loads
                #rhs
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_variants_need_the_monomials_up_to_2k() {
        // So that both bind them from the same helper, `monomials_to_2k`.
        for d in 1..=3 {
            for k in 0..=4 {
                for proportional in [true, false] {
                    assert_eq!(Plan::new(d, k, proportional).max_degree(), 2 * k, "d{d}k{k}");
                }
            }
        }
    }

    #[test]
    fn moment_counts_of_the_module_docs() {
        assert_eq!(
            (Plan::new(2, 2, false).s.len(), Plan::new(2, 2, true).s.len()),
            (28, 15)
        );
        assert_eq!(
            (Plan::new(3, 2, false).s.len(), Plan::new(3, 2, true).s.len()),
            (61, 35)
        );
    }
}
