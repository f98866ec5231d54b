# Inner control layers that run at the physics rate inside the compiled kernel (DESIGN.md §4,
# layers 3 and 4): redundancy resolution and the valve feed-forward + PID. The env's
# `joint_velocity` and `toolpoint_velocity` action modes use them, and so does the analytic
# controller. SI units.

joint_velocity_limits: [0.30, 0.40, 0.12]
  # rad/s, rad/s, m/s: symmetric limits v^U = -v^L per joint. About 80 % of what each valve can
  # deliver at the nominal rig's mid-range moment arm (boom: 5 L/min / A_A at dp_N = 0.066 m/s
  # over r ≈ 0.13 m ≈ 0.5 rad/s; telescope 0.136 m/s), kept lower for the boom, which carries
  # the load. They weight the pseudo-inverse (eq. 10) and scale the joint-velocity action.

nullspace_gain: 0.5
  # k_h (1/s) in q̇0 = -k_h ∂h/∂q (eq. 13 with the sign that lowers h): slow self-motion, well
  # below the 10 Hz hydraulic mode, so it never competes with tracking.

min_pressure_drop: 3.5e5
  # Pa: the feed-forward (eq. 19) divides by √|Δp|; below 10 % of dp_N it uses this value, so a
  # chamber near supply or tank pressure cannot demand an unbounded opening.

pid:                          # on the cylinder-velocity error (m/s) -> spool opening (-)
  kp: [6.0, 6.0, 4.0]         # s/m: about half the feed-forward slope A/Q_N·√(dp_N/dp)
                              # (12.6, 12.0, 7.4 s/m at 5 MPa), a loop gain below 1 that leaves
                              # the oil-spring resonance undisturbed
  ki: [60.0, 60.0, 40.0]      # 1/m: integral time kp/ki = 0.1 s removes the steady-state
                              # error from load-dependent pressure in a few control steps
  kd: [0.0, 0.0, 0.0]         # s²/m: off; the measured velocity is too noisy to differentiate
