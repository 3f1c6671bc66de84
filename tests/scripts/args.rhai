// ARGS is a constant array (empty under the harness).
import "testing" as t;
t::assert_eq(type_of(ARGS), "array", "ARGS is an array");
t::assert_eq(ARGS.len(), 0, "no arguments under the harness");
