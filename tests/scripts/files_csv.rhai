// CSV and text files through the sandbox (the harness points the output
// folder at a temporary directory).
import "testing" as t;

let path = out_path("table.csv");
write_csv(path, ["id", "name", "value"], [[0, "floor", 0.5], [1, "a, \"quoted\" wall", 1.25e-3]]);
let rows = read_csv(path);
t::assert_eq(rows.len(), 3, "header + 2 rows");
t::assert_eq(rows[0], ["id", "name", "value"], "header");
t::assert_eq(rows[1][0], 0, "ints come back as ints");
t::assert_eq(rows[2][1], "a, \"quoted\" wall", "quoting round-trips");
t::assert_near(rows[2][2], 1.25e-3, 0.0, "floats round-trip exactly");

write_text(out_path("notes/readme.txt"), "hello\n");
t::assert_eq(read_text(out_path("notes/readme.txt")), "hello\n", "text round-trip, folders created");
t::assert_true(file_exists(out_path("table.csv")), "file_exists");
t::assert_true(!file_exists("no_such_file.txt"), "file_exists on a missing file");

// Ragged rows are refused.
let caught = "";
try { write_csv(out_path("bad.csv"), ["a", "b"], [[1]]); } catch (e) { caught = e; }
t::assert_true(caught.contains("row 1 has 1 cells"), caught);
t::assert_true(!file_exists(out_path("bad.csv")), "no half-written file");
