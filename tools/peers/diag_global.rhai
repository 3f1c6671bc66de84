// Diagnostic: the Cornell box's global-pass image (flat leaves) and local
// passes A–D, to locate where energy is lost against the path tracer.
//   penumbra --out out/peers/cornell_diag run tools/peers/diag_global.rhai
import "scenes" as scenes;
let s = scenes::cornell_box().scene;
let cam = camera(#{ eye: [0.278, 0.273, -0.800], target: [0.278, 0.273, 0.0], up: [0, 1, 0], fov: 39.3, width: 256, height: 256 });
let g = global_pass(s, #{ accuracy: "high" });
g.render(cam).save(out_path("global.exr"));
for meth in ["A", "B", "C", "D"] {
    local_pass(g, #{ method: meth }).render(cam).save(out_path(`local_${meth}.exr`));
}
let tot = 0.0;
for i in 0..s.polygon_count() { let b = g.average_radiosity(i); tot += s.polygon(i).area * (b[0] + b[1] + b[2]) / 3.0; }
print(`area-weighted grey radiosity ${tot}`);
