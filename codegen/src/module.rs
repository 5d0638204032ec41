//! One pair's module: its items, assembled from the emitting stages, and its header.
//!
//! It exists to put the pieces of one `(d, k)` module together (the monomial helpers of
//! [`crate::rows`], the two assembly methods of [`crate::moments`], the rows, the forwarding LU
//! methods of [`crate::lu`]) into one `impl Pair for Generated`, each function emitted once, and
//! to print the header from the operation counts of that very code ([`Header::recount`], through
//! [`crate::count`]). It imports every emitting stage, [`crate::format`](mod@crate::format) and [`crate::count`];
//! only [`crate::dispatch`] imports it.

use crate::count::{self, Counts, Ops};
use crate::format;
use crate::lu;
use crate::moments::{self, Plan};
use crate::multi_index;
use crate::rows;
use crate::tokens::{doc, int};
use proc_macro2::{Literal, TokenStream};
use quote::quote;
use std::fmt::Write as _;

/// The module's name and file stem: `d2_k2`.
pub fn module_name(d: usize, k: u32) -> String {
    format!("d{d}_k{k}")
}

/// The items of the module for `(d, k)`, without its header.
pub fn module_items(d: usize, k: u32) -> TokenStream {
    let m = multi_index::count(d, k);
    let g = k as usize + 1;
    let prop_plan = Plan::new(d, k, true);
    let gen_plan = Plan::new(d, k, false);
    let helpers = rows::monomial_helpers(d, k);
    let assemble_proportional = moments::assemble(&prop_plan, m);
    let assemble_general = moments::assemble(&gen_plan, m);
    let (tp, tg) = (int(prop_plan.t.len()), int(gen_plan.t.len()));
    let weights = rows::weights(d, k, m);
    let lu_methods = lu::methods(m);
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
    quote! {
        // Everything comes from the parent (`solve/generated`), so the library can move its
        // layers without the generator following.
        use super::{Isa, LANES, Lanes, Pair, Source};

        #header_doc
        pub struct Generated;

        /// Multi-indices of the unknowns, docs/method.md §6 order.
        pub const MULTI_INDICES: [[u8; 3]; #ml] = [#(#indices),*];

        #helpers

        impl Pair<#dl, #gl, #ml> for Generated {
            const MULTI_INDICES: [[u8; 3]; #ml] = MULTI_INDICES;
            const T_PROPORTIONAL: usize = #tp;
            const T_GENERAL: usize = #tg;

            #assemble_proportional
            #assemble_general
            #weights
            #lu_methods
        }
    }
}

/// The counts of one assembly variant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Variant {
    /// Number of `S` moments (lane sums once per target).
    pub s: usize,
    /// Number of `T` moments per field (lane sums once per field and target).
    pub t: usize,
    /// Per neighbour, shared by the fields: monomials and `S`.
    pub per_neighbour: Ops,
    /// Per neighbour and field: `T`.
    pub per_field_neighbour: Ops,
    /// Per target: the entries of `Â`.
    pub per_target: Ops,
    /// Per target and field: the entries of `b̂`.
    pub per_field: Ops,
}

impl Variant {
    fn from_counts(c: Counts) -> Variant {
        Variant {
            s: c.per_call.sums,
            t: c.per_field.sums,
            per_neighbour: c.per_neighbour,
            per_field_neighbour: c.per_field_neighbour,
            per_target: c.per_call,
            per_field: c.per_field,
        }
    }
}

/// Everything the header of a module states, recounted from its code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Header {
    /// The dimension.
    pub d: usize,
    /// The order.
    pub k: u32,
    /// The number of unknowns.
    pub m: usize,
    /// `assemble_proportional`.
    pub proportional: Variant,
    /// `assemble_general`.
    pub general: Variant,
    /// `weights`, per neighbour.
    pub weights: Ops,
    /// `lu_factor`, per call.
    pub factor: Ops,
    /// `lu_solve`, per call.
    pub solve: Ops,
}

fn mul_add(o: Ops) -> String {
    let mut s = format!("{} mul + {} add", o.muls(), o.adds());
    if o.div > 0 {
        let _ = write!(s, " + {} div", o.div);
    }
    s
}

fn mul_add_div(o: Ops) -> String {
    format!("{} mul + {} add + {} div", o.muls(), o.adds(), o.div)
}

impl Header {
    /// Recounts the header of `(d, k)` from the syntax tree of its module (`module`, the items of
    /// the file) and of its shared LU module (`lu`, the items of `lu_{M}`: `lu_factor` and
    /// `lu_solve`). Fails when a function is missing or has operations where the header has no
    /// place for them.
    pub fn recount(d: usize, k: u32, module: &[syn::Item], lu: &[syn::Item]) -> Result<Header, String> {
        let counts = count::count_items(module)?;
        let get = |name: &str| {
            counts
                .get(&format!("Generated::{name}"))
                .copied()
                .ok_or_else(|| format!("the module has no method `{name}`"))
        };
        let weights = get("weights")?;
        let none = Ops::default();
        if weights.per_call != none || weights.per_field != none || weights.per_field_neighbour != none {
            return Err("`weights` has operations outside its loop over neighbours".into());
        }
        let lu_counts = count::count_items(lu)?;
        let per_call_only = |name: &str| {
            let c = lu_counts
                .get(name)
                .ok_or_else(|| format!("the LU module has no `{name}`"))?;
            if c.has_loops() {
                return Err(format!("`{name}` has loops"));
            }
            Ok::<_, String>(c.per_call)
        };
        Ok(Header {
            d,
            k,
            m: multi_index::count(d, k),
            proportional: Variant::from_counts(get("assemble_proportional")?),
            general: Variant::from_counts(get("assemble_general")?),
            weights: weights.per_neighbour,
            factor: per_call_only("lu_factor")?,
            solve: per_call_only("lu_solve")?,
        })
    }

    /// The header's comment lines, ending with a blank line.
    pub fn render(&self) -> String {
        let Header { d, k, m, .. } = *self;
        let mut h = String::new();
        let _ = writeln!(
            h,
            "// Generated by ksph-codegen {} for d = {d}, k = {k} (M = {m} unknowns). Do not edit:",
            env!("CARGO_PKG_VERSION"),
        );
        let _ = writeln!(
            h,
            "// `cargo run -p ksph-codegen -- --print d{d}k{k}` prints this module."
        );
        h.push_str(
            "// Operation counts, recounted from the code below: a lane-vector operation counts once per neighbour, \
             an fma as 1 mul + 1 add, lane sums not at all.\n",
        );
        for (what, v) in [
            ("Proportional moments (Gaussian, one h)", &self.proportional),
            ("General moments", &self.general),
        ] {
            let _ = writeln!(
                h,
                "// {what}: {} S + {} T per field; per neighbour {} and {} per field; per target {} flops and {} per field.",
                v.s,
                v.t,
                mul_add(v.per_neighbour),
                mul_add(v.per_field_neighbour),
                v.per_target.flops(),
                v.per_field.flops(),
            );
        }
        let _ = writeln!(h, "// Rows W: per neighbour {}.", mul_add(self.weights));
        let _ = writeln!(
            h,
            "// LU (`{}` in pairs.rs, shared by every pair with M = {m}): {}; each solve: {}.",
            lu::module_ident(m),
            mul_add_div(self.factor),
            mul_add_div(self.solve),
        );
        h.push('\n');
        h
    }
}

/// The module text of one pair, header included.
pub fn module_text(d: usize, k: u32) -> Result<String, String> {
    let file = format::parse(module_items(d, k))?;
    let lu = format::parse(lu::codelets(multi_index::count(d, k)))?;
    let header = Header::recount(d, k, &file.items, &lu.items)?;
    Ok(header.render() + &format::format(&file)?)
}
