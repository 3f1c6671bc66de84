// Assertions for acceptance scripts: `import "testing" as t;`
// Each throws an error naming what was checked, so a failing script says why.

/// Throws unless |a - b| <= tol.
fn assert_near(a, b, tol, what) {
    let d = a - b;
    if d < 0.0 { d = -d; }
    if !(d <= tol) {
        throw `${what}: expected ${b} ± ${tol}, got ${a} (off by ${d})`;
    }
}

/// Throws unless every element of the arrays (e.g. colours [r, g, b]) is
/// within tol.
fn assert_all_near(a, b, tol, what) {
    if a.len() != b.len() {
        throw `${what}: expected ${b.len()} values, got ${a.len()}`;
    }
    for i in 0..a.len() {
        let d = a[i] - b[i];
        if d < 0.0 { d = -d; }
        if !(d <= tol) {
            throw `${what}: element ${i}: expected ${b[i]} ± ${tol}, got ${a[i]} (${a} against ${b})`;
        }
    }
}

/// Throws unless the condition holds.
fn assert_true(cond, what) {
    if !cond {
        throw `${what}: expected true`;
    }
}

/// Throws unless a == b.
fn assert_eq(a, b, what) {
    if a != b {
        throw `${what}: expected ${b}, got ${a}`;
    }
}

/// Throws unless lo <= x <= hi.
fn assert_between(x, lo, hi, what) {
    if !(x >= lo && x <= hi) {
        throw `${what}: expected a value in [${lo}, ${hi}], got ${x}`;
    }
}

/// Throws unless the relative difference |a - b| / |b| is within rel.
fn assert_rel(a, b, rel, what) {
    let d = a - b;
    if d < 0.0 { d = -d; }
    let m = b;
    if m < 0.0 { m = -m; }
    if !(d <= rel * m) {
        throw `${what}: expected ${b} within ${rel * 100.0}%, got ${a}`;
    }
}
