//! Export of the derivative tables `P_{r,m}` as JSON, for `sympy_ref/check_derivative_tables.py`.
//!
//! Format: `{"generator", "convention", "pairs": [{"d", "k", "multi_indices": [[..]..],
//! "derivatives": [{"r": [..], "name": "xy", "terms": [{"m": 2, "monomials":
//! [{"exponent": [1, 1], "coefficient": 1}]}]}]}]}`. Only non-zero `P_{r,m}` are listed.
//!
//! This stage exists so that the tables the generated code is built from can be checked outside
//! Rust (`cargo run -p ksph-codegen -- --export-json FILE`). It imports [`crate::multi_index`]
//! and [`crate::radial`]; no stage imports it.

use crate::{multi_index, radial};
use std::fmt::Write as _;

fn int_list(v: &[u32]) -> String {
    let items: Vec<String> = v.iter().map(u32::to_string).collect();
    format!("[{}]", items.join(", "))
}

/// The tables for `pairs` as one JSON document.
pub fn derivative_tables(pairs: &[(usize, u32)]) -> String {
    let mut s = String::new();
    s.push_str("{\n");
    let _ = writeln!(s, "  \"generator\": \"ksph-codegen {}\",", env!("CARGO_PKG_VERSION"));
    s.push_str(
        "  \"convention\": \"D^r w(|y|) = sum_m P_{r,m}(y) F_m(q), q = |y|, F_0 = w, F_{m+1}(q) = F_m'(q)/q\",\n",
    );
    s.push_str("  \"pairs\": [\n");
    for (pi, &(d, k)) in pairs.iter().enumerate() {
        let alphas: Vec<String> = multi_index::up_to(d, k).iter().map(|a| int_list(a)).collect();
        let _ = writeln!(
            s,
            "    {{\"d\": {d}, \"k\": {k}, \"multi_indices\": [{}],",
            alphas.join(", ")
        );
        s.push_str("     \"derivatives\": [\n");
        let table = radial::table(d, k);
        for (ri, entry) in table.iter().enumerate() {
            let terms: Vec<String> = entry
                .by_m
                .iter()
                .enumerate()
                .filter(|(_, p)| !p.is_zero())
                .map(|(m, p)| {
                    let monos: Vec<String> = p
                        .ordered_terms()
                        .iter()
                        .map(|(e, c)| format!("{{\"exponent\": {}, \"coefficient\": {c}}}", int_list(e)))
                        .collect();
                    format!("{{\"m\": {m}, \"monomials\": [{}]}}", monos.join(", "))
                })
                .collect();
            let comma = if ri + 1 < table.len() { "," } else { "" };
            let _ = writeln!(
                s,
                "       {{\"r\": {}, \"name\": \"{}\", \"terms\": [{}]}}{comma}",
                int_list(&entry.r),
                multi_index::letters(&entry.r),
                terms.join(", ")
            );
        }
        let comma = if pi + 1 < pairs.len() { "," } else { "" };
        let _ = writeln!(s, "     ]}}{comma}");
    }
    s.push_str("  ]\n}\n");
    s
}
