read_text("../secret"); write_text("/tmp/y", "z"); import "a" as a;
