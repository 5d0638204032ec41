//! The operation counts in every header are those of the written code: each default module's
//! text, and the `lu_{M}` module of `pairs.rs` it forwards to, are parsed back and recounted, and
//! the recount must print the header the module starts with. Closed forms for the LU and the
//! moment loops check the counter itself, independently of the emitters.

use ksph_codegen::count::Ops;
use ksph_codegen::module::Header;
use ksph_codegen::moments::Plan;
use ksph_codegen::multi_index;

/// The items of module `lu_{m}` of a parsed `pairs.rs`.
fn lu_module(pairs: &syn::File, m: usize) -> &[syn::Item] {
    let name = format!("lu_{m}");
    pairs
        .items
        .iter()
        .find_map(|item| match item {
            syn::Item::Mod(md) if md.ident == name => md.content.as_ref().map(|(_, items)| &items[..]),
            _ => None,
        })
        .unwrap_or_else(|| panic!("pairs.rs has no `mod {name}`"))
}

/// The header recounted from the written text of `(d, k)`.
fn recount(d: usize, k: u32, pairs: &syn::File) -> (Header, String) {
    let text = ksph_codegen::module_text(d, k).unwrap();
    let file = syn::parse_file(&text).unwrap();
    let header = Header::recount(d, k, &file.items, lu_module(pairs, multi_index::count(d, k))).unwrap();
    (header, text)
}

fn default_pairs_file() -> syn::File {
    syn::parse_file(&ksph_codegen::dispatch_text(&ksph_codegen::default_pairs()).unwrap()).unwrap()
}

#[test]
fn every_default_header_equals_a_recount_of_its_text() {
    let pairs = default_pairs_file();
    for (d, k) in ksph_codegen::default_pairs() {
        let (header, text) = recount(d, k, &pairs);
        let printed: Vec<&str> = text.lines().take_while(|l| l.starts_with("//")).collect();
        let recounted = header.render();
        let recounted: Vec<&str> = recounted.lines().filter(|l| !l.is_empty()).collect();
        assert_eq!(
            printed, recounted,
            "d{d}k{k}: the header is not the recount of the code"
        );
    }
}

fn ops(add: usize, mul: usize, fma: usize, div: usize, sums: usize) -> Ops {
    Ops {
        add,
        mul,
        fma,
        div,
        sums,
    }
}

#[test]
fn lu_counts_have_their_closed_forms() {
    let pairs = default_pairs_file();
    for (d, k) in ksph_codegen::default_pairs() {
        let (h, _) = recount(d, k, &pairs);
        let m = h.m;
        // Column c eliminates n = M − 1 − c rows: n multiplications by the inverse pivot and n²
        // multiply-subtracts; one division per column but the last.
        let n2: usize = (1..m).map(|n| n * n).sum();
        let n1: usize = (1..m).sum();
        assert_eq!(h.factor, ops(n2, n1 + n2, 0, m - 1, 0), "d{d}k{k} factor");
        // Every off-diagonal entry once (multiply-subtract), every diagonal one a division.
        assert_eq!(h.solve, ops(m * (m - 1), m * (m - 1), 0, m, 0), "d{d}k{k} solve");
    }
}

#[test]
fn moment_loop_counts_have_their_closed_forms() {
    let pairs = default_pairs_file();
    for (d, k) in ksph_codegen::default_pairs() {
        let (h, _) = recount(d, k, &pairs);
        // Monomials of degree 2..=2k, one product each.
        let monomials = multi_index::count(d, 2 * k) - d.min(multi_index::count(d, 2 * k) - 1) - 1;
        for (variant, plan) in [
            (&h.proportional, Plan::new(d, k, true)),
            (&h.general, Plan::new(d, k, false)),
        ] {
            let is_zero = |g: &[u32]| multi_index::degree(g) == 0;
            let s_plain = plan.s.iter().filter(|(_, g)| is_zero(g)).count();
            let t_plain = plan.t.iter().filter(|(_, b)| is_zero(b)).count();
            let t_ms: std::collections::BTreeSet<usize> = plan.t.iter().map(|(m, _)| *m).collect();
            assert_eq!((variant.s, variant.t), (plan.s.len(), plan.t.len()), "d{d}k{k}");
            // `s += g` for γ = 0, an fma for every other moment.
            assert_eq!(
                variant.per_neighbour,
                ops(s_plain, monomials, plan.s.len() - s_plain, 0, 0),
                "d{d}k{k} per neighbour"
            );
            // `v_m = g_m * f` per radial function used, then the T moments like the S ones.
            assert_eq!(
                variant.per_field_neighbour,
                ops(t_plain, t_ms.len(), plan.t.len() - t_plain, 0, 0),
                "d{d}k{k} per field and neighbour"
            );
            // One lane sum per moment.
            assert_eq!(variant.per_target.sums, plan.s.len());
            assert_eq!(variant.per_field.sums, plan.t.len());
        }
    }
}
