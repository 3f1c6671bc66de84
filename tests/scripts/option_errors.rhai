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

// Counts that would overflow or never end are refused up front: 2^32 rays
// wrapped the strata count to 0 (a division by zero), and a plot over
// ±1e308 or 600 decades sent plotters' tick search into an endless loop.
let lit = scene();
lit.add_quad([0, 0, 0], [0, 0, 1], [1, 0, 0], diffuse(0.5));
lit.add_quad([0, 1, 0], [1, 0, 0], [0, 0, 1], material(#{ emission: [1, 1, 1] }));
e = error_of(|| global_pass(lit, #{ visibility_rays: 5000000000 }));
t::assert_true(e.contains("expected 1 to 65536 for `visibility_rays`, got 5000000000"), e);
e = error_of(|| global_pass(lit, #{ visibility_rays: 65537 }));
t::assert_true(e.contains("got 65537"), e);
e = error_of(|| plot(#{ x: [0, 1], y: [[-1e308, 1e308]] }).save(out_path("huge.png")));
t::assert_true(e.contains("cannot plot the y axis") && e.contains("1e300"), e);
e = error_of(|| plot(#{ x: [1, 2], y: [[1e-300, 1e300]], log_y: true }).save(out_path("decades.png")));
t::assert_true(e.contains("at most 300 decades"), e);
t::assert_true(!file_exists(out_path("huge.png")) && !file_exists(out_path("decades.png")), "no file for a refused plot");

// D1/D2 wedges are sources' vertices × the scene's edges: a budget stops
// their enumeration before they fill memory.
let room = scene();
room.add_quad([-2, 0, -2], [0, 0, 4], [4, 0, 0], diffuse(0.5));
room.add_box([-0.5, 0, -0.5], [0.5, 1, 0.5], diffuse(0.5));
room.add_quad([-0.25, 2, -0.25], [0.5, 0, 0], [0, 0, 0.5], material(#{ emission: [5, 5, 5] }));
e = error_of(|| discontinuities(room, #{ max_wedges: 5 }));
t::assert_true(e.contains("more than 5 D1/D2 wedges") && e.contains("raise max_wedges"), e);
e = error_of(|| discontinuities(room, #{ max_wedges: 0 }));
t::assert_true(e.contains("expected a positive integer for `max_wedges`, got 0"), e);
t::assert_true(discontinuities(room, #{ max_wedges: 1000 }).count() > 0, "a budget with room to spare");
