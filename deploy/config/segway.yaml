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
  backend: simulated        # simulated (CVODE) | serial (a motor board, docs/hardware.md)
  serial:                   # the motor board's line (plant.backend: serial)
    device: ""              # e.g. /dev/ttyACM0 (segway-plant --device overrides)
    baud: 921600
    watchdog_ms: 20         # the board turns the motor off after this long without a command
    handshake_timeout_ms: 1000
    frame_timeout_periods: 5  # no sensor frame this long: backend fault (2 on a real board)
    rate_bandwidth_hz: 50   # the encoder rate estimator's bandwidth

controller:
  dispatch: listener        # the law on Fast DDS's receive thread (waitset: on a thread of its own; docs/performance.md)
  spin_us: 0                # poll this long either side of the next state's due time (0: block)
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
  rider:                    # the rider (m2) estimated while balancing, the law scheduled for it
    online: false           # true: estimate and schedule (docs/controllers.md, "The rider online")
    min_kg: 35.0            # the schedule's range [kg]
    max_kg: 125.0
    grid_kg: 5.0            # one law every grid_kg, blended between the two nearest
    memory_s: 0.5           # forgetting time constant of the fit [s]
    max_rate_kg_s: 1000.0   # the fastest the law's rider may change [kg/s]
    estimator: fit          # fit (least squares: exact states) | ekf (a Kalman filter: states through sensors)
    ekf_walk_kg: 0.5        # ekf: m2's random walk [kg/sqrt(s)]
    ekf_angle_noise_rad: 0.0003   # ekf: the encoders' angles' noise (phi0, phi2)
    ekf_imu_noise_rad: 0.002      # ekf: the IMU angle's (phi1)
    ekf_gyro_noise_rad_s: 0.01    # ekf: the gyro's (omega1)
    ekf_converged_kg: 1.5   # ekf: converged once m2's standard deviation is below this
  drive:                    # driving at a commanded speed (segway-drive; docs/controllers.md, "Steady motions")
    min_limit_angle_deg: 10.0  # the envelope keeps the narrow side's limit angle at least this [deg]
    envelope_fraction: 0.8  # speed limit = this × the speed where the narrow side is min_limit_angle_deg
    max_accel: 0.5          # the reference's largest acceleration, and a controlled stop's [m/s²]
    max_jerk: 2.0           # the reference's largest jerk: its S-curve's corners [m/s³]
    position_window_m: 0.05 # the reference position stays this close to the measured one [m]
    setpoint_timeout_ms: 250  # an older setpoint is lost: controlled stop (also the topic's deadline)

simulation:
  integrator: cvode         # cvode (adaptive BDF, the reference) | rk4 (fixed step, cheaper at high rates)
  rtol: 1.0e-10
  atol: 1.0e-12
  rk4_max_step: 5.0e-5      # rk4: the longest sub-step [s]
  initial_state: {phi0_deg: 0.0, phi1_deg: 12.7, phi2_deg: -13.5, omega0: 6.0, omega1: 0.0, omega2: 0.0}

loop:
  period_us: 1000           # 1 kHz
  deadline_us: 3000         # DDS deadline: ≥ period + 1 ms (Fast DDS truncates to whole ms)
  command_timeout_us: 3000  # a command answering a state older than this is stale: 0 V
  max_command_v: 1000.0     # a demand beyond this is a fault, rejected (up to it, clamped to u0)
  controllers: [1]          # controller ids by priority, primary first ([1, 2]: a hot-standby pair)
  failback_states: 500      # the primary takes command back after answering this many states in a row
  cpu_dma_latency_us: -1    # PM QoS while running (0: keep CPUs out of deep idle; -1: no request)

supervisor:
  margin_degraded: 0.8      # |e·q| / (u0|β|/λ1) at which RUN becomes DEGRADED
  margin_safe_stop: 1.0     # outside the controllability strip: SAFE_STOP
  command_loss_safe_stop_ms: 500
  status_period_us: 10000
  recovery_horizon_ms: 1000 # beyond the strip, SAFE_STOP only if full voltage cannot bring the margin below 0.95 this fast
  model_uncertainty: 0.05   # the plant is not its model: SAFE_STOP only if no plant within +-5 % on c_u, c_v, m2, l recovers

dds:
  domain: 0
  qos_file: ../qos/segway_qos.xml   # relative to this file's folder
  profile: default
  # true: data-sharing where the family's QoS allow. Off: in Fast DDS 2.9.1 a peer killed at the
  # wrong moment takes the process that writes to it down (docs/faults.md, "A killed reader")
  data_sharing: false
  # true: under SCHED_FIFO, Fast DDS's own threads at normal scheduling, only the loop's real-time
  # (faster loop at 5 kHz, slower discovery: docs/performance.md)
  housekeeping_normal: false
  # true: ROS 2's names on the wire (rt/segway/state, segway::msg::dds_::PlantState_), so that
  # `ros2 topic echo /segway/state` shows the loop; every process of the loop must agree.
  ros2_naming: false
  # Across hosts (docs/deployment.md): dds.profile udp, this host's address here or with
  # --address, and every host's in peers (or --peer, repeatable). Empty: the profile's own
  # (udp: 127.0.0.1, one host).
  address: ""
  peers: []
  # Instead of initial peers, Fast DDS discovery servers: "10.0.0.1:11811" (server 0 runs
  # `fastdds discovery -i 0 -l 10.0.0.1 -p 11811`); "a:p;b:q" for a redundant pair.
  discovery_server: ""
  security:
    pki: ""       # DDS Security: a folder made by deploy/security/make-pki.sh (needs profile udp)
    identity: ""  # empty: the service's own identity in it (plant, controller, supervisor)
