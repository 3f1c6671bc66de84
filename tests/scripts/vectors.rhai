// vec3 arithmetic and conversions.
import "testing" as t;

let a = vec3(1, 2, 3);
let b = vec3([4.0, 5.0, 6.0]);
t::assert_eq(a + b, vec3(5, 7, 9), "add");
t::assert_eq(b - a, vec3(3, 3, 3), "sub");
t::assert_eq(a * 2, vec3(2, 4, 6), "scale");
t::assert_eq(2.0 * a, vec3(2, 4, 6), "scale left");
t::assert_eq(-a, vec3(-1, -2, -3), "negate");
t::assert_near(dot(a, b), 32.0, 0.0, "dot");
t::assert_near(dot(a, [1, 0, 0]), 1.0, 0.0, "dot with an array");
t::assert_eq(cross(vec3(1, 0, 0), vec3(0, 1, 0)), vec3(0, 0, 1), "cross");
t::assert_near(vec3(3, 4, 0).length(), 5.0, 1e-15, "length");
t::assert_near(vec3(0, 0, 9).normalize().z, 1.0, 1e-15, "normalize");
t::assert_eq(a.to_array(), [1.0, 2.0, 3.0], "to_array");
t::assert_eq(`${a}`, "vec3(1.0, 2.0, 3.0)", "to_string");
t::assert_near(a.y, 2.0, 0.0, "getter");
