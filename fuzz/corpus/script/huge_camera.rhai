camera(#{ eye: [0, 0, 1], target: [0, 0, 0], width: 65536, height: 65536 });
