# Segway configuration. Every key is checked: an unknown key or an impossible value is
# refused (exit code 2) with a message naming the key. Units SI unless the name says so.

plant:                      # eq. (14) of the paper, I = m(ρ² + r²) (see docs/paper-reproduction.md)
  wheel:  {mass: 10.0, radius: 0.2, radius_of_gyration: 0.1}
  link1:  {mass: 25.0, radius_of_gyration: 0.1, com_distance: 0.25, length: 0.5}
  link2:  {mass: 50.0, radius_of_gyration: 0.3, com_distance: 0.25}
  gravity: 9.8
  spring: {stiffness: 100.0, damping: 5.0}   # c0 [N·m/rad], b0 [N·m·s/rad]
  motor:  {u0: 24.0, c_u: 2.0, c_v: 4.0}     # |u| ≤ u0 [V], L = c_u·u − c_v(ω1 − ω0)
  # or from the nameplate (c_u = L_stall/U_nom, c_v = (L_stall − L_rated)/ω_nom):
  # motor: {nameplate: {stall_torque: 48, rated_torque: 24, nominal_speed: 6, nominal_voltage: 24}}

controller:
  law: maxdoa               # pole_placement | lqr | maxdoa (the sections below)
  saturate: true            # |u| ≤ u0 in the controller as well as in the plant
  pole_placement:           # through the Frobenius form (11)-(13)
    lambda0: 3.0            # all six poles at −λ0 [1/s] (the paper's Fig. 4 design)
    poles: []               # or six explicit poles [1/s], complex ones as [re, im]
  lqr:                      # minimises ∫ qᵀQq + r u² dt
    q: [1.0, 100.0, 100.0, 1.0, 1.0, 1.0]   # diag(Q) over (φ0, φ1, φ2, ω0, ω1, ω2), each ≥ 0
    r: 0.01                 # weight of u² [1/V²], > 0
  maxdoa:                   # bounded-voltage modal design: the unstable mode gets the authority first
    unstable_rate: 6.0      # α [1/s]: z' = −α z while the outer loop is unsaturated
    wheel_rate: 1.5         # ε [1/s]: the wheel's zero mode decays as e^(−εt)
    wheel_authority: 0.4    # δ: the share of u0 the wheel loop may take from the unstable mode
    catch_rate: 0.3         # σ [1/s], two unstable modes: the slower rate of the law that catches far from upright

simulation:
  rtol: 1.0e-10
  atol: 1.0e-12
  initial_state: {phi0_deg: 0.0, phi1_deg: 12.7, phi2_deg: -13.5, omega0: 6.0, omega1: 0.0, omega2: 0.0}

loop:
  period_us: 1000           # 1 kHz
  deadline_us: 3000         # DDS deadline: ≥ period + 1 ms (Fast DDS truncates to whole ms)
  command_timeout_us: 3000  # a command answering a state older than this is stale: 0 V
  max_command_v: 1000.0     # a demand beyond this is a fault, rejected (up to it, clamped to u0)
  controllers: [1]          # controller ids by priority, primary first ([1, 2]: a hot-standby pair)
  failback_states: 500      # the primary takes command back after answering this many states in a row

supervisor:
  margin_degraded: 0.8      # |e·q| / (u0|β|/λ1) at which RUN becomes DEGRADED
  margin_safe_stop: 1.0     # outside the controllability strip: SAFE_STOP
  command_loss_safe_stop_ms: 500
  status_period_us: 10000
  recovery_horizon_ms: 1000 # beyond the strip, SAFE_STOP only if full voltage cannot bring the margin below 0.95 this fast

dds:
  domain: 0
  qos_file: ../qos/segway_qos.xml   # relative to this file's folder
  profile: default
