//! Operation counts recounted from the emitted syntax tree, for the module headers (FFTW's habit).
//!
//! This stage exists so that no emitter keeps a tally by hand: the header of every module is
//! printed from what [`count_file`] finds in the code that is actually written out, and a test
//! recounts the written text against its header. It depends on `syn` only, on no other stage.
//!
//! # What counts
//!
//! | syntax | counts as |
//! |---|---|
//! | `a + b`, `a - b`, `a += b`, `a -= b` | 1 add |
//! | `a * b`, `a *= b` | 1 mul |
//! | `a / b`, `a /= b` | 1 div |
//! | `I::fma(a, b, c)` (any call of a path ending in `fma`) | 1 fma, reported as 1 mul + 1 add |
//! | `v.sum()` | 1 lane sum (a horizontal reduction, `LANES − 1` adds at run time; not a flop here) |
//!
//! Comparisons, `abs`, `!`, negation, loads, stores and moves are not operations. Integer
//! arithmetic is left out: everything inside an index `x[…]` or a range `a..b` (both `usize` in
//! Rust), and any `+ - * /` with an integer literal or the constant `LANES` as an operand (the
//! lane step `c += LANES`). Arguments of macros (`debug_assert!(…)`) are opaque to `syn` and
//! never counted.
//!
//! A lane-vector operation (`p_x * p_y` on `I::V`) counts once, whatever `LANES` is: it
//! handles `LANES` neighbours, one lane each, so inside the loop over lane chunks one vector
//! operation is one operation *per neighbour*. Scalar and vector operands count alike
//! (`g_1 * 2.0` is 1 mul).
//!
//! # Where it counts
//!
//! The emitted functions have at most two kinds of loop, and an operation is attributed by the
//! loops around it ([`Counts`]): `while` is the loop over lane chunks (per neighbour), `for` the
//! loop over fields (per field), a `for` inside the `while` both; outside any loop, once per call
//! (per target for the assembly). Any other loop, or a nesting other than `for` inside `while`,
//! is an error: the counts would not mean what the header says. A call of another free function
//! of the same file (an emitted helper) counts as that function's operations, at the call.

use std::collections::BTreeMap;
use std::ops::{Add, AddAssign};
use syn::visit::Visit;

/// Operations by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Ops {
    /// Additions and subtractions.
    pub add: usize,
    /// Multiplications.
    pub mul: usize,
    /// Fused multiply-adds (`I::fma`).
    pub fma: usize,
    /// Divisions.
    pub div: usize,
    /// Horizontal lane sums (`.sum()`), not flops in these counts.
    pub sums: usize,
}

impl Ops {
    /// Multiplications with every fma counted as one.
    pub fn muls(&self) -> usize {
        self.mul + self.fma
    }

    /// Additions with every fma counted as one.
    pub fn adds(&self) -> usize {
        self.add + self.fma
    }

    /// Floating-point operations: an fma is two, a lane sum none.
    pub fn flops(&self) -> usize {
        self.add + self.mul + 2 * self.fma + self.div
    }
}

impl AddAssign for Ops {
    fn add_assign(&mut self, o: Self) {
        self.add += o.add;
        self.mul += o.mul;
        self.fma += o.fma;
        self.div += o.div;
        self.sums += o.sums;
    }
}

impl Add for Ops {
    type Output = Ops;

    fn add(mut self, o: Self) -> Ops {
        self += o;
        self
    }
}

/// The operations of one function, by the loops around them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    /// Outside any loop: once per call.
    pub per_call: Ops,
    /// In a `for` loop outside the `while` loop: once per field and call.
    pub per_field: Ops,
    /// In the `while` loop over lane chunks, outside a `for` loop: once per neighbour.
    pub per_neighbour: Ops,
    /// In a `for` loop inside the `while` loop: once per field and neighbour.
    pub per_field_neighbour: Ops,
}

impl Counts {
    /// Whether any operation runs in a loop.
    pub fn has_loops(&self) -> bool {
        let none = Ops::default();
        self.per_field != none || self.per_neighbour != none || self.per_field_neighbour != none
    }
}

impl AddAssign for Counts {
    fn add_assign(&mut self, o: Self) {
        self.per_call += o.per_call;
        self.per_field += o.per_field;
        self.per_neighbour += o.per_neighbour;
        self.per_field_neighbour += o.per_field_neighbour;
    }
}

/// The counts of every function in `file`: free functions by their name, methods of `impl`
/// blocks as `Type::method`.
pub fn count_file(file: &syn::File) -> Result<BTreeMap<String, Counts>, String> {
    count_items(&file.items)
}

/// [`count_file`] for the items of a file or of a module.
pub fn count_items(items: &[syn::Item]) -> Result<BTreeMap<String, Counts>, String> {
    let free: BTreeMap<String, &syn::Block> = items
        .iter()
        .filter_map(|item| match item {
            syn::Item::Fn(f) => Some((f.sig.ident.to_string(), &*f.block)),
            _ => None,
        })
        .collect();
    let mut memo = BTreeMap::new();
    for name in free.keys() {
        count_free(name, &free, &mut memo, &mut Vec::new())?;
    }
    let mut out = memo.clone();
    for item in items {
        let syn::Item::Impl(imp) = item else { continue };
        let ty = match &*imp.self_ty {
            syn::Type::Path(p) => p.path.segments.last().map(|s| s.ident.to_string()),
            _ => None,
        }
        .ok_or("an impl block of an unnamed type")?;
        for it in &imp.items {
            if let syn::ImplItem::Fn(f) = it {
                let counts = count_block(&f.block, &free, &mut memo, &mut Vec::new())?;
                out.insert(format!("{ty}::{}", f.sig.ident), counts);
            }
        }
    }
    Ok(out)
}

fn count_free(
    name: &str,
    free: &BTreeMap<String, &syn::Block>,
    memo: &mut BTreeMap<String, Counts>,
    stack: &mut Vec<String>,
) -> Result<Counts, String> {
    if let Some(c) = memo.get(name) {
        return Ok(*c);
    }
    if stack.iter().any(|s| s == name) {
        return Err(format!("`{name}` calls itself; its operations cannot be counted"));
    }
    stack.push(name.to_string());
    let counts = count_block(free[name], free, memo, stack)?;
    stack.pop();
    memo.insert(name.to_string(), counts);
    Ok(counts)
}

fn count_block(
    block: &syn::Block,
    free: &BTreeMap<String, &syn::Block>,
    memo: &mut BTreeMap<String, Counts>,
    stack: &mut Vec<String>,
) -> Result<Counts, String> {
    let mut v = Counter {
        free,
        memo,
        stack,
        in_while: false,
        in_for: false,
        counts: Counts::default(),
        error: None,
    };
    v.visit_block(block);
    match v.error {
        Some(e) => Err(e),
        None => Ok(v.counts),
    }
}

struct Counter<'a, 'm> {
    free: &'a BTreeMap<String, &'a syn::Block>,
    memo: &'m mut BTreeMap<String, Counts>,
    stack: &'m mut Vec<String>,
    in_while: bool,
    in_for: bool,
    counts: Counts,
    error: Option<String>,
}

impl Counter<'_, '_> {
    fn here(&mut self) -> &mut Ops {
        match (self.in_while, self.in_for) {
            (false, false) => &mut self.counts.per_call,
            (false, true) => &mut self.counts.per_field,
            (true, false) => &mut self.counts.per_neighbour,
            (true, true) => &mut self.counts.per_field_neighbour,
        }
    }

    fn fail(&mut self, e: String) {
        self.error.get_or_insert(e);
    }
}

/// An integer literal or the constant `LANES`, possibly parenthesised.
fn is_integer(e: &syn::Expr) -> bool {
    match e {
        syn::Expr::Lit(l) => matches!(l.lit, syn::Lit::Int(_)),
        syn::Expr::Path(p) => p.path.is_ident("LANES"),
        syn::Expr::Paren(p) => is_integer(&p.expr),
        _ => false,
    }
}

impl<'ast> Visit<'ast> for Counter<'_, '_> {
    fn visit_expr_binary(&mut self, e: &'ast syn::ExprBinary) {
        use syn::BinOp::*;
        let integer = is_integer(&e.left) || is_integer(&e.right);
        if !integer {
            match e.op {
                Add(_) | Sub(_) | AddAssign(_) | SubAssign(_) => self.here().add += 1,
                Mul(_) | MulAssign(_) => self.here().mul += 1,
                Div(_) | DivAssign(_) => self.here().div += 1,
                _ => {}
            }
        }
        syn::visit::visit_expr_binary(self, e);
    }

    fn visit_expr_call(&mut self, e: &'ast syn::ExprCall) {
        if let syn::Expr::Path(p) = &*e.func {
            let last = p.path.segments.last().map(|s| s.ident.to_string());
            if last.as_deref() == Some("fma") {
                self.here().fma += 1;
            } else if let (Some(name), 1) = (last, p.path.segments.len())
                && self.free.contains_key(&name)
            {
                match count_free(&name, self.free, self.memo, self.stack) {
                    Ok(callee) if !callee.has_loops() => *self.here() += callee.per_call,
                    Ok(callee) if !self.in_while && !self.in_for => self.counts += callee,
                    Ok(_) => self.fail(format!("`{name}` has loops and is called inside one")),
                    Err(err) => self.fail(err),
                }
            }
        }
        syn::visit::visit_expr_call(self, e);
    }

    fn visit_expr_method_call(&mut self, e: &'ast syn::ExprMethodCall) {
        if e.method == "sum" && e.args.is_empty() {
            self.here().sums += 1;
        }
        syn::visit::visit_expr_method_call(self, e);
    }

    fn visit_expr_index(&mut self, e: &'ast syn::ExprIndex) {
        // The index is a `usize`: only the indexed expression may hold operations.
        self.visit_expr(&e.expr);
    }

    fn visit_expr_range(&mut self, _: &'ast syn::ExprRange) {}

    fn visit_expr_while(&mut self, e: &'ast syn::ExprWhile) {
        if self.in_while || self.in_for {
            return self.fail("a `while` loop inside another loop".into());
        }
        self.in_while = true;
        syn::visit::visit_expr_while(self, e);
        self.in_while = false;
    }

    fn visit_expr_for_loop(&mut self, e: &'ast syn::ExprForLoop) {
        if self.in_for {
            return self.fail("a `for` loop inside another `for` loop".into());
        }
        self.in_for = true;
        syn::visit::visit_expr_for_loop(self, e);
        self.in_for = false;
    }

    fn visit_expr_loop(&mut self, _: &'ast syn::ExprLoop) {
        self.fail("a `loop`: only `while` (lane chunks) and `for` (fields) can be counted".into());
    }

    fn visit_expr_closure(&mut self, _: &'ast syn::ExprClosure) {
        self.fail("a closure: its operations run an unknown number of times".into());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn counts(code: &str) -> BTreeMap<String, Counts> {
        count_file(&syn::parse_file(code).unwrap()).unwrap()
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
    fn operators_and_fma_by_kind() {
        let c = counts("fn f() { let a = b * c + d; x[1] -= y * z; x[0] /= 2.0; q *= 3.0; r = I::fma(a, b, c); }");
        assert_eq!(c["f"].per_call, ops(2, 3, 1, 1, 0));
        assert_eq!(c["f"].per_call.muls(), 4);
        assert_eq!(c["f"].per_call.flops(), 8);
    }

    #[test]
    fn integer_arithmetic_is_not_counted() {
        let c = counts(
            "fn f() { w[0 * stride + c..][k + 1] = v; let t = &mut t[..nf * 6]; c += LANES; let n = 2 + 3; \
             if a[1][0].abs() > big { p = 1; } debug_assert!(w.len() >= 6 * stride); }",
        );
        assert_eq!(c["f"].per_call, Ops::default());
    }

    #[test]
    fn loops_choose_the_bucket() {
        let c = counts(
            "fn f() { let a = x * y; while c < n { let b = p * q + r; for f in t { u = u + v; } c += LANES; } \
             let s = a.sum(); for f in b { z = w * 2.0; } }",
        );
        let f = c["f"];
        assert_eq!(f.per_call, ops(0, 1, 0, 0, 1));
        assert_eq!(f.per_neighbour, ops(1, 1, 0, 0, 0));
        assert_eq!(f.per_field_neighbour, ops(1, 0, 0, 0, 0));
        assert_eq!(f.per_field, ops(0, 1, 0, 0, 0));
    }

    #[test]
    fn helpers_count_at_their_call() {
        let c = counts(
            "fn h([x]: [V; 1]) -> [V; 1] { [x * x] } fn g(x: V) -> V { let [y] = h::<I>([x]); y + y } \
             fn f() { while c < n { let z = g(a); } } impl T for S { fn m() { f() } }",
        );
        assert_eq!(c["g"].per_call, ops(1, 1, 0, 0, 0));
        assert_eq!(c["f"].per_neighbour, ops(1, 1, 0, 0, 0));
        assert_eq!(c["S::m"], c["f"]);
    }

    #[test]
    fn uncountable_shapes_are_errors() {
        for code in [
            "fn f() { loop { a = a * b; } }",
            "fn f() { for i in x { for j in y { a = a * b; } } }",
            "fn f() { for i in x { while c < n { a = a * b; } } }",
            "fn f() { let g = |x| x * x; }",
            "fn f() { f() }",
            "fn g() { while c < n { a = a * b; } } fn f() { while c < n { g() } }",
        ] {
            assert!(count_file(&syn::parse_file(code).unwrap()).is_err(), "{code}");
        }
    }
}
