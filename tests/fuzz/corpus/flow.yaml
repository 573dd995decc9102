plant: {wheel: {mass: 10, radius: 0.2}, spring: {stiffness: 250, damping: 15}, motor: {nameplate: {stall_torque: 60, rated_torque: 30, nominal_speed: 10, nominal_voltage: 30}}}
controller: {law: lqr, lqr: {q: [1, 10, 10, 1, 1, 1], r: 0.1}, pole_placement: {poles: [-1, -2, -3, -4, [-1, 1], [-1, -1]]}}
loop: {period_us: 500, deadline_us: 2000, controllers: [1, 2], failback_states: 100}
