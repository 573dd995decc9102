base: &b {mass: 10}
plant:
  wheel: *b
  link1: {mass: !!float 25, length: "0.5"}
supervisor: {margin_degraded: 0.9, margin_safe_stop: 0.8}
