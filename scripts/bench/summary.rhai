// Benchmark summary (issue 7 item 6): per-stage wall times on the exhibit
// room and the gallery beside the paper's (Lischinski, Tampieri, Greenberg,
// SIGGRAPH 1993, Tables 1 and 3, HP 9000/720), and HDMR against the HR
// emulation on the gallery at (about) equal triangle count.
//
// Run (from the repository root, after `cargo build --release`):
//   target/release/penumbra run scripts/bench/summary.rhai            # both scenes
//   target/release/penumbra run scripts/bench/summary.rhai exhibit    # ~1 s
//   target/release/penumbra run scripts/bench/summary.rhai gallery    # the slow part
// ARGS, any order: "exhibit" / "gallery" (default both); "low" / "medium" /
// "high" (the exhibit room's accuracy, default medium; the gallery always
// runs at medium as fig9_table3.rhai and the paper's Table 3); "A"–"D" (the
// HDMR shading method, default D as in the paper); "no-csv" (do not write
// out/bench/summary.csv).
//
// Stages are timed with `timestamp()` around each call, so every figure is
// wall time, except the local pass's split: its triangulation and shading
// run interleaved per polygon on all cores, and `m.stats()` reports their
// CPU seconds summed over the threads; the table shows the local pass's
// wall time apportioned by those CPU shares (marked *) and prints the CPU
// sums below it.
import "scenes" as scenes;

// ---- paper figures ----------------------------------------------------
// Table 1 ("Statistics for images in Figures 6 and 7. Timings are in seconds
// for execution on an HP 9000/720 workstation."), columns low / medium /
// high, exact figures as printed:
//   "initial linking 6 6 6"
//   "discontinuity comp. 1 1 1"
//   "hierarchical sol. 1 4 60"
//   "triangulation 0:53 0:81 2:78"   (read as 0.53 / 0.81 / 2.78 s: the
//                                     text extraction turned the decimal
//                                     point into a colon)
//   "method A 1 2 13", "method B 6 10 80", "method C 405 624 2633",
//   "method D 20 26 110"              (the local pass shading time)
// Table 1 has no total row: the total here is the sum of its rows for the
// method used, which the text confirms for method D at medium: "Image D2
// ... took considerably less time to compute (38 versus 83 and 150
// seconds" for A3 and B3): 6 + 1 + 4 + 0.81 + 26 = 37.81.
let table1 = #{
    initial_linking: [6, 6, 6], discontinuities: [1, 1, 1], hierarchical: [1, 4, 60],
    triangulation: [0.53, 0.81, 2.78],
    shading: #{ A: [1, 2, 13], B: [6, 10, 80], C: [405, 624, 2633], D: [20, 26, 110] }
};
// Table 3 ("Statistics for the comparison of hierarchical discontinuity
// meshing radiosity (HDMR) vs. hierarchical radiosity (HR) shown in Figure
// 9. All timings are for execution on an HP 9000/720 workstation."), in
// hr:min:sec, columns HDMR / HR:
//   "initial linking 2 : 16 : 27 2 : 16 : 27"            8187 / 8187 s
//   "discontinuity computations 0 : 09 : 06 0 : 00 : 00"  546 / 0 s
//   "hierarchical solution 0 : 16 : 42 3 : 58 : 01"       1002 / 14281 s
//   "triangulation 0 : 00 : 21 0 : 00 : 16"               21 / 16 s
//   "shading computations 0 : 33 : 49 0 : 00 : 51"        2029 / 51 s
//   "total time (hr:min:sec) 3 : 16 : 56 6 : 15 : 35"     11816 / 22535 s
//   "CDT elements 41; 090 41; 284"                        41090 / 41284
// (The HDMR rows sum to 11785 s, 31 s short of the printed total.) The HDMR
// shading row is method D: "The left image (HDMR) was generated using
// primary discontinuity segments in both passes with shading method D".
// Section 7: "the total computation time was almost twice as long for the
// HR solution" (22535 / 11816 = 1.91).
let table3 = #{
    HDMR: #{ initial_linking: 8187, discontinuities: 546, hierarchical: 1002, triangulation: 21,
             shading: 2029, total: 11816, cdt_elements: 41090 },
    HR: #{ initial_linking: 8187, discontinuities: 0, hierarchical: 14281, triangulation: 16,
           shading: 51, total: 22535, cdt_elements: 41284 }
};

// ---- HR emulation at equal triangle count ------------------------------
// As fig9_table3.rhai: regular subdivision, no discontinuities in either
// pass, method A, plain CDT (min_angle: 0). At medium the HR emulation
// stops at 3,766 elements against HDMR's ~20,800 (fig9's log), because its
// link bound does not see the shadows it misses. The paper's HR got its
// (equal) triangle count from a finer hierarchy (18,571 leaves against
// 3,733), so we do the same: a smaller global tolerance and min_area.
// Medium's min_area on the gallery is 0.0575 m² (2e-5 × size²), which caps
// HR at 9,810 elements even at tolerance 0.047, so HR_MIN_AREA lowers it.
// Calibrated on this gallery (element counts are deterministic; with
// min_area 0.002): tolerance 0.1 → 6,476 elements, 0.047 → 19,642, 0.045
// → 20,871, 0.04 → 26,602; HDMR (method D) has 20,845. Exact equality would need a search costing
// several HR runs, so the script reports both counts, uses the plain total
// ratio when they agree within COUNT_SLACK, and the time per triangle
// otherwise, and says which. (Refining HR's local mesh with
// `max_area_fraction` instead would add triangles that only interpolate
// the same coarse leaves, and needs min_angle > 0 to act at all; it is not
// the paper's HR.)
const HR_TOLERANCE = 0.045;
const HR_MIN_AREA = 0.002;
const COUNT_SLACK = 0.10;
const TARGET = 2.0;

// ---- arguments --------------------------------------------------------
let run_exhibit = false;
let run_gallery = false;
let exhibit_acc = "medium";
let method = "D";
let csv = true;
for a in ARGS {
    switch a {
        "exhibit" => { run_exhibit = true; }
        "gallery" => { run_gallery = true; }
        "low" | "medium" | "high" => { exhibit_acc = a; }
        "A" | "B" | "C" | "D" => { method = a; }
        "no-csv" => { csv = false; }
        _ => { throw `summary.rhai: unknown argument "${a}"; expected exhibit, gallery, low, medium, high, A, B, C, D or no-csv`; }
    }
}
if !run_exhibit && !run_gallery { run_exhibit = true; run_gallery = true; }

// ---- helpers ----------------------------------------------------------
/// x with `digits` decimals; integers as they are; "-" for ().
fn fmt(x, digits) {
    if type_of(x) == "()" { return "-"; }
    if type_of(x) == "i64" { return `${x}`; }
    if digits == 0 { return `${x.round().to_int()}`; }
    let p = 10.0 ** digits;
    `${(x * p).round() / p}`
}
/// A ratio: one decimal below 100, none above.
fn fmt_ratio(q) {
    if type_of(q) == "()" { return "-"; }
    if q >= 100.0 { return `${q.round().to_int()}`; }
    fmt(q, 1)
}
/// s right-aligned in n columns.
fn rpad(s, n) {
    let t = `${s}`;
    let out = "";
    for i in t.len()..n { out += " "; }
    out + t
}
/// s left-aligned in n columns.
fn lpad(s, n) {
    let t = `${s}`;
    for i in t.len()..n { t += " "; }
    t
}
/// paper / ours, or () when either is missing or ours is 0.
fn ratio(paper, ours) {
    if type_of(paper) == "()" || type_of(ours) == "()" { return (); }
    if ours.to_float() <= 0.0 { return (); }
    paper.to_float() / ours.to_float()
}

/// Runs discontinuities → global pass → local pass (HDMR: discontinuity
/// subdivision, every discontinuity in both passes) with wall times.
fn run_hdmr(s, accuracy, method) {
    let t_all = timestamp();
    let t = timestamp();
    let d = discontinuities(s, #{ sources: "emitters" });
    let disc = t.elapsed;
    t = timestamp();
    let g = global_pass(s, #{ accuracy: accuracy, subdivision: "discontinuity", discontinuities: d });
    let global = t.elapsed;
    t = timestamp();
    let m = local_pass(g, #{ method: method, discontinuities: d, min_angle: 0, adaptive: false });
    let local = t.elapsed;
    let total = t_all.elapsed;
    #{ disc: disc, global: global, local: local, total: total, d: d.stats(), g: g.stats(), m: m.stats() }
}

/// The stage rows of one run: [label, ours wall s, paper s, paper source].
fn stage_rows(r, paper, source) {
    let gs = r.g.seconds;
    let ms = r.m.seconds;
    // Linking, setup, refine and solve are wall-clock spans inside the
    // global pass; whatever the binding spends outside them goes to setup.
    let setup = (r.global - gs.linking - gs.refine - gs.solve).max(0.0);
    let cpu = ms.triangulation + ms.shading;
    let tri = if cpu > 0.0 { r.local * ms.triangulation / cpu } else { 0.0 };
    let shade = if cpu > 0.0 { r.local * ms.shading / cpu } else { 0.0 };
    [
        ["discontinuity location", r.disc, paper.discontinuities, source.discontinuities],
        ["initial linking", gs.linking, paper.initial_linking, source.initial_linking],
        ["global: other (setup, re-descent)", setup, (), ""],
        ["global: refine", gs.refine, (), ""],
        ["global: solve", gs.solve, (), ""],
        ["global: hierarchical (other+refine+solve)", setup + gs.refine + gs.solve, paper.hierarchical, source.hierarchical],
        ["local: triangulation*", tri, paper.triangulation, source.triangulation],
        [`local: shading (method ${r.m.method})*`, shade, paper.shading, source.shading],
        ["total", r.total, paper.total, source.total],
    ]
}

/// Prints one stage table; returns its CSV rows.
fn print_table(title, rows, scene) {
    let csv_rows = [];
    print(title);
    print(`${lpad("stage", 42)} ${rpad("ours (s)", 9)} ${rpad("paper (s)", 10)} ${rpad("paper/ours", 11)}  paper row`);
    for row in rows {
        let q = ratio(row[2], row[1]);
        print(`${lpad(row[0], 42)} ${rpad(fmt(row[1], 3), 9)} ${rpad(fmt(row[2], 2), 10)} ${rpad(fmt_ratio(q), 11)}  ${row[3]}`);
        csv_rows.push([scene, row[0], row[1], if type_of(row[2]) == "()" { "" } else { row[2] },
                       if type_of(q) == "()" { "" } else { q }, row[3]]);
    }
    csv_rows
}

let csv_rows = [];

print("penumbra benchmark summary: our wall seconds against the paper's HP 9000/720 seconds");

// ---- exhibit room (Table 1) -------------------------------------------
if run_exhibit {
    let col = switch exhibit_acc { "low" => 0, "medium" => 1, _ => 2 };
    let acc_name = exhibit_acc;
    let s = scenes::exhibit_room();
    let r = run_hdmr(s, exhibit_acc, method);
    let p = #{
        discontinuities: table1.discontinuities[col], initial_linking: table1.initial_linking[col],
        hierarchical: table1.hierarchical[col], triangulation: table1.triangulation[col],
        shading: table1.shading[method][col]
    };
    p.total = p.discontinuities + p.initial_linking + p.hierarchical + p.triangulation + p.shading;
    let src = #{
        discontinuities: `T1 "discontinuity comp." ${acc_name}`, initial_linking: `T1 "initial linking" ${acc_name}`,
        hierarchical: `T1 "hierarchical sol." ${acc_name}`, triangulation: `T1 "triangulation" ${acc_name}`,
        shading: `T1 "method ${method}" ${acc_name}`, total: "sum of the T1 rows above"
    };
    print("");
    csv_rows += print_table(`Exhibit room (${r.g.input_polygons} polygons), ${exhibit_acc} accuracy, method ${method}: ${r.d.discontinuity_segments} discontinuity segments, ${r.g.leaf_nodes} leaves, ${r.m.cdt_elements} CDT elements`,
                stage_rows(r, p, src), "exhibit");
    print(`* local pass ${fmt(r.local, 3)} s wall, split by CPU seconds summed over threads: triangulation ${fmt(r.m.seconds.triangulation, 3)}, shading ${fmt(r.m.seconds.shading, 3)}`);
}

// ---- gallery (Table 3) and HDMR vs HR ---------------------------------
if run_gallery {
    let s = scenes::gallery();
    let h = run_hdmr(s, "medium", method);
    let src = #{
        discontinuities: `T3 "discontinuity computations" HDMR`, initial_linking: `T3 "initial linking" HDMR`,
        hierarchical: `T3 "hierarchical solution" HDMR`, triangulation: `T3 "triangulation" HDMR`,
        shading: `T3 "shading computations" HDMR (method D)`, total: `T3 "total time" HDMR`
    };
    print("");
    csv_rows += print_table(`Gallery (${h.g.input_polygons} polygons), HDMR, medium accuracy, method ${method}: ${h.d.discontinuity_segments} discontinuity segments, ${h.g.leaf_nodes} leaves, ${h.m.cdt_elements} CDT elements`,
                stage_rows(h, table3.HDMR, src), "gallery");
    print(`* local pass ${fmt(h.local, 3)} s wall, split by CPU seconds summed over threads: triangulation ${fmt(h.m.seconds.triangulation, 3)}, shading ${fmt(h.m.seconds.shading, 3)}`);

    // HR emulation.
    let t = timestamp();
    let g = global_pass(s, #{ accuracy: "medium", tolerance: HR_TOLERANCE, min_area: HR_MIN_AREA, subdivision: "regular", discontinuities: "none" });
    let hr_global = t.elapsed;
    let t2 = timestamp();
    let m = local_pass(g, #{ method: "A", discontinuities: "none", min_angle: 0, adaptive: false });
    let hr_local = t2.elapsed;
    let hr_total = t.elapsed;
    let gs = g.stats();
    let ms = m.stats();

    let n_hdmr = h.m.cdt_elements;
    let n_hr = ms.cdt_elements;
    let diff = (n_hr - n_hdmr).to_float() / n_hdmr.to_float();
    let equal = diff.abs() <= COUNT_SLACK;
    let total_ratio = hr_total / h.total;
    let per_tri_ratio = (hr_total / n_hr.to_float()) / (h.total / n_hdmr.to_float());
    let verdict_ratio = if equal { total_ratio } else { per_tri_ratio };
    let basis = if equal {
        `total time: the triangle counts agree within ${fmt(COUNT_SLACK * 100.0, 0)} % (HR ${fmt(diff * 100.0, 1)} % against HDMR)`
    } else {
        `time per triangle: the counts differ by ${fmt(diff * 100.0, 1)} % (more than ${fmt(COUNT_SLACK * 100.0, 0)} %)`
    };
    print("");
    print("Gallery: HDMR against the HR emulation (paper Table 3 / Section 7)");
    print(`  HDMR: discontinuity subdivision, every discontinuity in both passes, method ${method}, medium`);
    print(`  HR:   regular subdivision, no discontinuities, method A, medium with tolerance ${HR_TOLERANCE}, min_area ${HR_MIN_AREA} (calibrated for equal triangle count)`);
    print(`${lpad("", 22)} ${rpad("HDMR", 9)} ${rpad("HR", 9)} ${rpad("paper HDMR", 11)} ${rpad("paper HR", 9)}`);
    let cmp = [
        ["CDT elements", n_hdmr, n_hr, table3.HDMR.cdt_elements, table3.HR.cdt_elements],
        ["leaf nodes", h.g.leaf_nodes, gs.leaf_nodes, 3733, 18571],
        ["global pass (s)", h.global, hr_global, (), ()],
        ["local pass (s)", h.local, hr_local, (), ()],
        ["total (s)", h.total, hr_total, table3.HDMR.total, table3.HR.total],
        ["ms per 1000 triangles", 1e6 * h.total / n_hdmr.to_float(), 1e6 * hr_total / n_hr.to_float(),
         1e6 * 11816.0 / 41090.0, 1e6 * 22535.0 / 41284.0],
    ];
    for row in cmp {
        print(`${lpad(row[0], 22)} ${rpad(fmt(row[1], 3), 9)} ${rpad(fmt(row[2], 3), 9)} ${rpad(fmt(row[3], 0), 11)} ${rpad(fmt(row[4], 0), 9)}`);
        csv_rows.push(["gallery HDMR vs HR", row[0] + " HDMR", row[1], if type_of(row[3]) == "()" { "" } else { row[3] }, "", "T3 HDMR"]);
        csv_rows.push(["gallery HDMR vs HR", row[0] + " HR", row[2], if type_of(row[4]) == "()" { "" } else { row[4] }, "", "T3 HR"]);
    }
    print(`HR/HDMR total time: ${fmt(total_ratio, 2)}; per triangle: ${fmt(per_tri_ratio, 2)} (paper: ${fmt(22535.0 / 11816.0, 2)} total, ${fmt((22535.0 / 41284.0) / (11816.0 / 41090.0), 2)} per triangle)`);
    let pass = verdict_ratio >= TARGET;
    print(`HDMR speed-up over HR = ${fmt(verdict_ratio, 2)}x by ${basis}; target >= ${fmt(TARGET, 1)}x: ${if pass { "PASS" } else { "FAIL" }}`);
    csv_rows.push(["gallery HDMR vs HR", "HR/HDMR total", total_ratio, 22535.0 / 11816.0, "", "T3 total time HR / HDMR"]);
    csv_rows.push(["gallery HDMR vs HR", "HR/HDMR per triangle", per_tri_ratio, (22535.0 / 41284.0) / (11816.0 / 41090.0), "", "T3"]);
    csv_rows.push(["gallery HDMR vs HR", "verdict", verdict_ratio, TARGET, if pass { "PASS" } else { "FAIL" }, basis]);
}

if csv {
    let path = write_csv(out_path("bench/summary.csv"), ["scene", "row", "ours", "paper", "paper_over_ours", "note"], csv_rows);
    print("");
    print(`wrote ${path}`);
}
