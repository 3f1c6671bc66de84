let s = scene();
s.add_quad([0, 0, 0], [0, 0, 1], [1, 0, 0], diffuse(0.5));
print(s);
