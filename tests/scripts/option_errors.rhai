// Option maps: unknown keys list the valid ones; wrong types name the key.
import "testing" as t;

fn error_of(f) {
    try { f.call(); } catch (e) { return e; }
    throw "expected an error";
}

let e = error_of(|| material(#{ reflectence: [0.5, 0.5, 0.5] }));
t::assert_true(e.contains("unknown option `reflectence`"), e);
t::assert_true(e.contains("did you mean `reflectance`"), e);
t::assert_true(e.contains("`reflectance`, `emission`"), e);

e = error_of(|| material(#{ reflectance: "red" }));
t::assert_true(e.contains("expected a colour [r, g, b] for `reflectance`"), e);

e = error_of(|| scene().add_box([0, 0], [1, 1, 1], diffuse(0.5)));
t::assert_true(e.contains("expected a point") && e.contains("`min`"), e);

e = error_of(|| vec3(1, "two", 3));
t::assert_true(e.contains("expected a number for `y`"), e);

e = error_of(|| scene().add_box([0, 0, 0], [1, 1, 1], 42));
t::assert_true(e.contains("expected a material"), e);
