import "scenes" as scenes;
let s = scenes::exhibit_room();
let d = discontinuities(s, #{ sources: "emitters" });
let g = global_pass(s, #{ accuracy: "low", discontinuities: d });
for meth in ["D"] { let m = local_pass(g, #{ method: meth, min_angle: 0, discontinuities: "none" }); let st = m.stats(); print(`  ${meth}: cdt ${st.cdt_elements} calls ${st.shading_calls} ${st.seconds}`); }
