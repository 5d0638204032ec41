//! Assembly of `Â` and `b̂` through moments (the structure of METHOD.md §3's matrix).
//!
//! Every entry `Â_{rα} = Σ_j W_{rj} y_j^α / α!` with `W_{rj} = Σ_m P_{r,m}(y_j) G_{m,j}` is a
//! fixed integer combination of the moments `S_{m,γ} = Σ_j G_{m,j} y_j^γ` (`γ = α + β`, `β` a
//! monomial of `P_{r,m}`), and `b̂_r` of `T_{m,β} = Σ_j G_{m,j} f_j y_j^β`. There are far fewer
//! distinct moments than entries (28 against 36 for d = 2, k = 2; 61 against 100 for d = 3,
//! k = 2), so the loop over neighbours accumulates moments and the entries are formed once per
//! target. When the radial functions are proportional, `G_m = c_m G_0` (the Gaussian with one `h`
//! per target: `c_m = (−2)^m`), only `S_γ = Σ_j G_0 y^γ` for `|γ| ≤ 2k` are needed (15 and 35).

use crate::emit::{OpCount, comment, doc, float, int};
use crate::multi_index::{self, MultiIndex};
use crate::radial;
use proc_macro2::TokenStream;
use quote::{format_ident, quote};
use std::collections::BTreeMap;

fn add(a: &[u32], b: &[u32]) -> MultiIndex {
    a.iter().zip(b).map(|(x, y)| x + y).collect()
}

fn mono(beta: &[u32]) -> proc_macro2::Ident {
    format_ident!("p_{}", multi_index::ident(beta))
}

/// Which moments a pair needs.
pub struct Plan {
    pub d: usize,
    pub k: u32,
    /// `(m, γ)` for the general variant, `(0, γ)` for the proportional one.
    pub s: Vec<(usize, MultiIndex)>,
    /// `(m, β)` of the right-hand-side moments.
    pub t: Vec<(usize, MultiIndex)>,
    pub proportional: bool,
}

impl Plan {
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

/// The monomials `p_β = y^β` for `1 ≤ |β| ≤ max`, each one product of a lower one. With
/// `load_from_batch`, the coordinates `p_x, …` are first loaded from `batch.y`; otherwise they
/// are already bound.
pub fn emit_monomials(d: usize, max: u32, ops: &mut OpCount, load_from_batch: bool) -> TokenStream {
    let mut out = TokenStream::new();
    let axes = ["x", "y", "z"];
    for (i, axis) in axes.iter().enumerate().take(d) {
        if !load_from_batch {
            break;
        }
        let name = format_ident!("p_{}", axis);
        let i = int(i);
        out.extend(quote! { let #name = I::V::load(&batch.y[#i][c..]); });
    }
    if max >= 2 {
        out.extend(comment(
            "Monomials y^beta, each the product of a lower one and one coordinate.",
        ));
    }
    for n in 2..=max {
        for beta in multi_index::of_degree(d, n) {
            let i = beta.iter().rposition(|&b| b > 0).expect("degree ≥ 2");
            let mut parent = beta.clone();
            parent[i] -= 1;
            let (name, parent, axis) = (mono(&beta), mono(&parent), format_ident!("p_{}", axes[i]));
            out.extend(quote! { let #name = #parent * #axis; });
            ops.mul += 1;
        }
    }
    out
}

/// `acc + g · p_γ` (or `acc + g` for `γ = 0`), fused where the ISA allows.
fn accumulate(acc: TokenStream, g: &TokenStream, gamma: &[u32], ops: &mut OpCount) -> TokenStream {
    ops.add += 1;
    if multi_index::degree(gamma) == 0 {
        quote! { #acc = #acc + #g; }
    } else {
        ops.mul += 1;
        let p = mono(gamma);
        quote! { #acc = I::fma(#g, #p, #acc); }
    }
}

/// `Σ_m c_m Σ_β coef · X(m, α + β)` as an expression over scalar moment names.
fn combination(
    plan: &Plan,
    terms: &BTreeMap<usize, Vec<(MultiIndex, i64)>>,
    name: impl Fn(usize, &[u32]) -> TokenStream,
    ops: &mut OpCount,
) -> TokenStream {
    let mut sum: Option<TokenStream> = None;
    for (&m, list) in terms {
        let mut inner: Option<TokenStream> = None;
        for (g, coef) in list {
            let x = name(m, g);
            let term = if *coef == 1 {
                x
            } else {
                ops.mul += 1;
                let c = float(*coef as f64);
                quote! { #x * #c }
            };
            inner = Some(match inner {
                None => term,
                Some(i) => {
                    ops.add += 1;
                    quote! { #i + #term }
                }
            });
        }
        let inner = inner.expect("non-empty");
        let term = if plan.proportional {
            ops.mul += 1;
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
            Some(s) => {
                ops.add += 1;
                quote! { #s + #term }
            }
        });
    }
    sum.unwrap_or_else(|| quote! { 0.0 })
}

/// The moment-based assembly of one variant. Returns the function and its operation counts per
/// neighbour (loop) and per target (forming the entries).
pub fn emit(plan: &Plan, m_unknowns: usize) -> (TokenStream, OpCount, OpCount) {
    let (d, k) = (plan.d, plan.k);
    let g_count = k as usize + 1;
    let alphas = multi_index::up_to(d, k);
    let table = radial::table(d, k);
    let nt = plan.t.len();
    let mut per_neighbour = OpCount::default();
    let mut per_target = OpCount::default();

    let monomials = emit_monomials(d, plan.max_degree(), &mut per_neighbour, false);
    let mut init = TokenStream::new();
    let mut body = comment(if plan.proportional {
        "S_gamma += G_0 y^gamma: every G_m is ratios[m] G_0."
    } else {
        "S_{m,gamma} += G_m y^gamma."
    });
    let mut finish = TokenStream::new();
    let coords: Vec<_> = ["x", "y", "z"]
        .iter()
        .take(d)
        .map(|a| format_ident!("p_{}", a))
        .collect();
    let gs: Vec<_> = (0..g_count).map(|m| format_ident!("g_{}", m)).collect();
    let loads = quote! { let ([#(#coords),*], [#(#gs),*]) = src.load::<I>(c); };
    for (m, gamma) in &plan.s {
        let s = plan.s_ident(*m, gamma);
        let g = format_ident!("g_{}", m);
        init.extend(quote! { let mut #s = I::V::ZERO; });
        body.extend(accumulate(quote! { #s }, &quote! { #g }, gamma, &mut per_neighbour));
        finish.extend(quote! { let #s = #s.sum(); });
    }
    // Right-hand sides: T_{m,β} += (G_m f) y^β for each field.
    let mut field_body = TokenStream::new();
    let t_ms: std::collections::BTreeSet<usize> = plan.t.iter().map(|(m, _)| *m).collect();
    for &m in &t_ms {
        let g = format_ident!("g_{}", m);
        let v = format_ident!("v_{}", m);
        per_neighbour.mul += 1;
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
        field_body.extend(accumulate(quote! { #acc }, &quote! { #v }, beta, &mut per_neighbour));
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
            let expr = combination(
                plan,
                &shifted,
                |m, g| {
                    let s = plan.s_ident(m, g);
                    quote! { #s }
                },
                &mut per_target,
            );
            let ail = int(ai);
            let fact = multi_index::factorial(alpha);
            entries.extend(if fact == 1 {
                quote! { a[#ril][#ail] = #expr; }
            } else {
                per_target.div += 1;
                let f = float(fact as f64);
                quote! { a[#ril][#ail] = (#expr) / #f; }
            });
        }
        let expr = combination(
            plan,
            &by_m,
            |m, b| {
                let name = format_ident!("t{}_{}", if plan.proportional { 0 } else { m }, multi_index::ident(b));
                quote! { #name }
            },
            &mut OpCount::default(),
        );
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
    let code = quote! {
        #docs
        #[inline(always)]
        pub fn #name<I: Isa, S: Source<#dl, #gl>>(src: &S, #ratios_param a: &mut [[f64; #ml]; #ml], b: &mut [[f64; #ml]], t: &mut [[f64; LANES]]) {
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
    };
    (code, per_neighbour, per_target)
}
