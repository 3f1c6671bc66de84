import "scenes" as scenes;
let s = scenes::exhibit_room();
let g = global_pass(s, #{ accuracy: "low" });
let m = local_pass(g, #{ method: "D", min_angle: 0 }); print(`D: ${m.stats().cdt_elements} ${m.stats().seconds}`);
