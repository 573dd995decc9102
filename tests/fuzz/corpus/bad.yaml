plant:
  spring: {stiffness: .nan, damping: -1}
  motor: {u0: 24, nameplate: {stall_torque: 1}}
controller: {law: maxdoa, maxdoa: {wheel_authority: 1.5}}
loop: {controllers: [1, 1, 0], period_us: 10}
unknown_section: {x: 1}
