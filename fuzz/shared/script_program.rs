//! The `script_api` fuzz target's input decoding: bytes become a Rhai
//! program that always parses and calls only the bound API, so mutations
//! are spent on scenes, options and the order of stages rather than in
//! Rhai's parser (where most of the `script` target's mutations end).
//! Shared by `fuzz_targets/script_api.rs` and the normal test suite
//! (`tests/it/reliability.rs`), so both run exactly the same generator.
//!
//! A program builds a scene from up to six shapes (or a library scene),
//! may locate discontinuities, runs the global pass, the local pass or
//! `solve`, then makes up to twelve queries and exports. Every statement
//! after the scene's creation sits in its own `try`, so one refused call
//! (a bad id, an option out of range) does not hide the rest. Values come
//! from small tables of ordinary and hostile numbers (0, 1e-9, 1e300,
//! negative reflectance, NaN), options from the API's own key lists plus
//! an unknown key now and then. Bytes run out as zeros, so every input,
//! even an empty one, is a program. Its value is the type names of the
//! discontinuity set, global and local solutions it made (`()` for none).

/// Reads choices from the input, zeros once it is used up.
struct Choices<'a> {
    data: &'a [u8],
    at: usize,
}

impl Choices<'_> {
    fn byte(&mut self) -> u8 {
        let b = self.data.get(self.at).copied().unwrap_or(0);
        self.at += 1;
        b
    }

    /// A number in 0..n (n ≥ 1).
    fn below(&mut self, n: usize) -> usize {
        usize::from(self.byte()) % n.max(1)
    }

    /// True with probability about 1 / n.
    fn one_in(&mut self, n: usize) -> bool {
        self.below(n) == 0
    }

    fn pick<'t>(&mut self, table: &[&'t str]) -> &'t str {
        table[self.below(table.len())]
    }

    /// A value from `values`, where those marked `!` are refused (or
    /// exceed a budget): drawn one time in eight, so most stages run.
    fn value<'t>(&mut self, values: &[&'t str]) -> &'t str {
        let valid: Vec<&'t str> = values
            .iter()
            .filter(|v| !v.starts_with('!'))
            .copied()
            .collect();
        if valid.is_empty() || self.one_in(8) {
            self.pick(values).trim_start_matches('!')
        } else {
            self.pick(&valid)
        }
    }

    /// A coordinate: mostly small values on a grid, sometimes hostile.
    fn coord(&mut self) -> String {
        if self.one_in(40) {
            return self
                .pick(&[
                    "1e-9",
                    "-1e-9",
                    "1e-300",
                    "1e9",
                    "1e300",
                    "-1e300",
                    "(0.0 / 0.0)",
                    "(1.0 / 0.0)",
                    "0.1234567",
                ])
                .to_string();
        }
        let steps = i32::from(self.byte() % 17) - 8;
        format!("{:?}", f64::from(steps) * 0.25)
    }

    fn point(&mut self) -> String {
        let (x, y, z) = (self.coord(), self.coord(), self.coord());
        if self.one_in(3) {
            format!("vec3({x}, {y}, {z})")
        } else {
            format!("[{x}, {y}, {z}]")
        }
    }

    fn points(&mut self, min: usize, max: usize) -> String {
        let n = min + self.below(max - min + 1);
        let pts: Vec<String> = (0..n).map(|_| self.point()).collect();
        format!("[{}]", pts.join(", "))
    }

    /// A colour from `table`, whose first `valid` entries are accepted
    /// values; a refused one (reflectance 1, negative emission) one time in
    /// eight.
    fn colour(&mut self, table: &[&str], valid: usize) -> String {
        let t = if self.one_in(8) {
            table
        } else {
            &table[..valid]
        };
        if self.one_in(2) {
            let v = self.pick(t);
            format!("[{v}, {v}, {v}]")
        } else {
            let (r, g, b) = (self.pick(t), self.pick(t), self.pick(t));
            format!("[{r}, {g}, {b}]")
        }
    }

    /// A polygon id: one the scene handed out, or a raw integer.
    fn id(&mut self) -> String {
        if self.one_in(8) {
            self.pick(&["0", "1", "-1", "99", "9223372036854775807"])
                .to_string()
        } else {
            format!("ids[{} % ids.len()]", self.byte())
        }
    }

    /// An option map: a random subset of `(key, values)`, each with a
    /// value from its table, and now and then a key the call rejects.
    fn options(&mut self, keys: &[(&str, &[&str])]) -> String {
        let mut out: Vec<String> = Vec::new();
        let mut used: Vec<&str> = Vec::new();
        for (key, values) in keys {
            // A map literal may not name a key twice (a parse error).
            if used.contains(key) {
                continue;
            }
            used.push(key);
            if self.one_in(3) {
                let value = self.value(values);
                out.push(format!("{key}: {value}"));
            }
        }
        // Budgets the input did not set keep each program well under a
        // second (a fuzz timeout is 10 s under ASan): unbounded, one 15-polygon scene whose emitter touches a box
        // refined to 124,000 links in 10 s at "low" (the default accuracy,
        // "medium", ran past 100 s).
        for (key, value) in BUDGETS {
            if keys.iter().any(|(k, _)| k == key) && !used_set(&out, key) {
                out.push(format!("{key}: {value}"));
            }
        }
        if self.one_in(24) {
            out.push("bogus: 1".to_string());
        }
        format!("#{{ {} }}", out.join(", "))
    }
}

/// Whether an option list already sets `key`.
fn used_set(out: &[String], key: &str) -> bool {
    out.iter().any(|o| o.split(':').next() == Some(key))
}

/// Values for the options that bound a stage's work, when not drawn.
const BUDGETS: &[(&str, &str)] = &[
    ("accuracy", "\"low\""),
    ("max_links", "5000"),
    ("max_nodes", "2000"),
    ("max_elements", "500"),
];

const REFLECTANCE: &[&str] = &["0.5", "0.2", "0.0", "0.8", "0.99", "1.0", "1.5", "-0.1"];
const VALID_REFLECTANCE: usize = 5;
const EMISSION: &[&str] = &["5.0", "1.0", "0.0", "10.0", "1e6", "-1.0"];
const VALID_EMISSION: usize = 5;
const ORDERS: &[&str] = &[
    "[\"D0\", \"D1\", \"D2\"]",
    "[\"D0\"]",
    "[\"D0\", \"D1\"]",
    "[\"D2\"]",
    "[]",
    "![\"D3\"]",
];
const DISC: &[&str] = &["d", "\"none\"", "\"d0\"", "\"all\"", "!\"some\""];
const SOURCES: &[&str] = &["\"emitters\"", "s.emitters()", "[ids[0]]", "[]", "![-1]"];

/// The global pass's options with values to draw from.
const GLOBAL: &[(&str, &[&str])] = &[
    (
        "accuracy",
        &["\"low\"", "\"low\"", "\"medium\"", "!\"ultra\""],
    ),
    ("tolerance", &["0.5", "0.1", "0.01", "!0.0", "!-1.0"]),
    ("min_area", &["0.05", "0.01", "1e-4", "0.0", "!-1.0"]),
    (
        "subdivision",
        &["\"regular\"", "\"discontinuity\"", "!\"quadtree\""],
    ),
    ("discontinuities", DISC),
    ("sources", SOURCES),
    ("cull_threshold", &["0.0", "1e-3", "0.5", "!-1.0"]),
    ("visibility_rays", &["1", "4", "16", "!0", "!100000"]),
    ("max_nodes", &["!1", "!10", "1000", "!20000"]),
    ("max_links", &["!1", "!10", "1000", "!50000"]),
    ("max_iterations", &["!0", "1", "3", "100"]),
];

/// The local pass's options with values to draw from.
const LOCAL: &[(&str, &[&str])] = &[
    ("method", &["\"A\"", "\"B\"", "\"C\"", "\"D\"", "!\"E\""]),
    ("discontinuities", DISC),
    ("adaptive", &["true", "false"]),
    ("adaptive_tolerance", &["0.1", "0.01", "!0.0", "!-1.0"]),
    ("max_rounds", &["!0", "1", "2", "!-1"]),
    ("min_angle", &["0.0", "10.0", "20.7", "34.0", "!40.0"]),
    ("max_triangles", &["1", "16", "200", "!0"]),
    ("max_area_fraction", &["0.01", "0.1", "1.0", "!0.0"]),
    ("max_elements", &["!1", "50", "!2000", "!0"]),
];

const CAMERA: &[(&str, &[&str])] = &[
    (
        "eye",
        &["[0, 1, 5]", "[1, 1, -4]", "![0, 0, 0]", "![0, 1e300, 0]"],
    ),
    ("target", &["[0, 0.5, 0]", "[0, 0, 0]", "[1, 1, 1]"]),
    ("up", &["[0, 1, 0]", "[0, 0, 1]", "![0, 0, 0]"]),
    ("fov", &["60.0", "10.0", "179.0", "!0.0", "!200.0"]),
    ("width", &["8", "24", "64", "!0", "!100000"]),
    ("height", &["6", "16", "48", "!-1"]),
];

const IMAGE: &[(&str, &[&str])] = &[
    ("width", &["8", "16", "32", "!0"]),
    ("height", &["8", "16", "32", "!0"]),
    ("samples", &["1", "2", "!0"]),
    (
        "overlay",
        &[
            "\"none\"",
            "\"mesh\"",
            "\"discontinuities\"",
            "\"leaves\"",
            "\"edges\"",
            "!\"x\"",
        ],
    ),
];

/// The Rhai program `data` encodes (see the module documentation).
pub fn program(data: &[u8]) -> String {
    let mut c = Choices { data, at: 0 };
    let mut p = String::new();
    let mut line = |s: String| {
        p.push_str(&s);
        p.push('\n');
    };
    if c.one_in(32) {
        // Not "gallery" or "exhibit_room": their discontinuities and
        // linking alone take longer than a fuzz timeout under ASan (all
        // nine timeouts of the first script_api campaign were the gallery).
        let name = c.pick(&["\"pyramid_floor\"", "\"atrium\""]);
        line(format!(
            "let s = scene(); try {{ s = scene_library({name}); }} catch (e) {{ print(e); }}"
        ));
    } else {
        line("let s = scene();".into());
    }
    line("let ids = [];".into());
    for i in 0..3 {
        let (r, e) = (
            c.colour(REFLECTANCE, VALID_REFLECTANCE),
            c.colour(EMISSION, VALID_EMISSION),
        );
        // The first material emits unless the input says otherwise, so most
        // scenes have a source.
        let body = match (i, c.below(4)) {
            (0, 0..=2) => format!("emission: {e}"),
            (0, _) | (_, 0) => format!("reflectance: {r}, emission: {e}"),
            _ => format!("reflectance: {r}"),
        };
        // A refused material (reflectance 1) leaves a grey one.
        line(format!(
            "let m{i} = diffuse(0.5); try {{ m{i} = material(#{{ {body} }}); }} catch (e) {{ print(e); }}"
        ));
    }
    let shapes = 1 + c.below(6);
    for _ in 0..shapes {
        let mat = format!("m{}", c.below(3));
        let call = match c.below(8) {
            0 | 1 => format!(
                "ids.push(s.add_quad({}, {}, {}, {mat}))",
                c.point(),
                c.point(),
                c.point()
            ),
            2 => format!("ids.append(s.add_box({}, {}, {mat}))", c.point(), c.point()),
            3 => format!(
                "ids.append(s.add_room({}, {}, {mat}))",
                c.point(),
                c.point()
            ),
            4 => format!("ids.push(s.add_polygon({}, {mat}))", c.points(3, 6)),
            5 => format!("ids.append(s.add_face({}, {mat}))", c.points(3, 7)),
            6 => format!(
                "ids.append(s.add_prism({}, {}, {mat}))",
                c.points(3, 5),
                c.coord()
            ),
            _ => format!(
                "ids.append(s.add_pyramid({}, {}, {mat}))",
                c.points(3, 5),
                c.point()
            ),
        };
        line(format!("try {{ {call}; }} catch (e) {{ print(e); }}"));
    }
    line("let d = (); let g = (); let m = (); let a = (); let b = ();".into());
    if c.one_in(2) {
        let sources = c.value(SOURCES);
        let orders = c.value(ORDERS);
        line(format!(
            "try {{ d = discontinuities(s, #{{ sources: {sources}, orders: {orders} }}); print(d.count()); }} catch (e) {{ print(e); }}"
        ));
    }
    if c.one_in(5) {
        let opts = c.options(&[GLOBAL, LOCAL].concat());
        line(format!(
            "try {{ m = solve(s, {opts}); g = m.global(); }} catch (e) {{ print(e); }}"
        ));
    } else {
        let opts = c.options(GLOBAL);
        line(format!(
            "try {{ g = global_pass(s, {opts}); }} catch (e) {{ print(e); }}"
        ));
        if !c.one_in(4) {
            let opts = c.options(LOCAL);
            line(format!(
                "try {{ m = local_pass(g, {opts}); }} catch (e) {{ print(e); }}"
            ));
        }
    }
    let queries = c.below(13);
    for _ in 0..queries {
        // An expression is printed; a statement (an assignment, a push,
        // a save) runs as it is.
        let (q, expr) = match c.below(24) {
            0 => (format!("g.radiosity({}, {})", c.id(), c.point()), true),
            1 => (format!("g.average_radiosity({})", c.id()), true),
            2 => (format!("g.leaves({}).len()", c.id()), true),
            3 => (format!("d.segments({})", c.id()), true),
            4 => (format!("d.count({})", c.pick(&["\"D0\"", "\"D1\"", "\"D2\"", "\"D7\""])), true),
            5 => (format!("{}.stats()", c.pick(&["d", "g", "m"])), true),
            6 | 7 => (format!("m.radiosity({}, {})", c.id(), c.point()), true),
            8 => (format!("m.radiosity_bound({}, {})", c.id(), c.point()), true),
            9 => (format!("m.triangles({}).len()", c.id()), true),
            10 => (format!("s.polygon({})", c.id()), true),
            11 => {
                let q = c.pick(&["diagnostics", "coincident_pairs", "bounds", "total_area", "emitters"]);
                (format!("s.{q}()"), true)
            }
            12 => (format!("s.set_material({}, m{})", c.id(), c.below(3)), false),
            13 => (format!("ids.push(s.add_quad({}, [1, 0, 0], [0, 0, 1], m0))", c.point()), false),
            14 | 15 => {
                let cam = c.options(CAMERA);
                let who = c.pick(&["m", "g"]);
                let opts = c.options(&[IMAGE[2], IMAGE[3]]);
                (format!("a = {who}.render(camera({cam}), {opts})"), false)
            }
            16 => {
                let opts = c.options(IMAGE);
                (format!("b = m.polygon_image({}, {opts})", c.id()), false)
            }
            17 => (format!("a.pixel({}, {})", c.below(40), c.below(40)), true),
            18 => {
                let name = c.pick(&["\"a.png\"", "\"a.exr\"", "\"a.jpg\"", "\"../a.png\""]);
                let exposure = c.pick(&["1.0", "0.0", "-2.0", "1e300"]);
                (format!("a.save(out_path({name}), #{{ exposure: {exposure} }})"), false)
            }
            19 => {
                let name = c.pick(&["\"m.ply\"", "\"m.glb\"", "\"m.obj\"", "\"m\""]);
                let k = c.pick(&["1", "2", "4", "0", "100000"]);
                (format!("m.save_mesh(out_path({name}), #{{ subdivisions: {k} }})"), false)
            }
            20 => {
                let scale = c.pick(&["0.5", "1.0", "0.0", "-1.0"]);
                (format!("difference(a, b, #{{ scale: {scale}, legend: {} }}).rms", c.one_in(2)), true)
            }
            21 => (
                "write_csv(out_path(\"t.csv\"), [\"id\", \"r\"], [[1, 0.5], [\"x\", -1]]); print(read_csv(out_path(\"t.csv\")))".to_string(),
                false,
            ),
            22 => (
                "plot(#{ x: [1, 2, 3], y: [[1, 4, 9]], labels: [\"q\"], log_y: true }).save(out_path(\"p.png\"))".to_string(),
                false,
            ),
            _ => (format!("m = local_pass(g, {})", c.options(LOCAL)), false),
        };
        if expr {
            line(format!("try {{ print({q}); }} catch (e) {{ print(e); }}"));
        } else {
            line(format!("try {{ {q}; }} catch (e) {{ print(e); }}"));
        }
    }
    // The program's value: how far the pipeline got.
    line("[type_of(d), type_of(g), type_of(m)]".into());
    p
}
