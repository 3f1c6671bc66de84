let x = "x"; loop { x += x; }
