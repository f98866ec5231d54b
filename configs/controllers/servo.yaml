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
  # The feed-forward (eq. 19) already tracks a joint-velocity step to about 2.5 %; the PID only
  # removes what the load-dependent pressure leaves. The critically centred valve gives the oil
  # spring (boom ≈ 10 Hz) almost no damping, so a proportional term at the physics rate soon
  # excites it: on the nominal rig kp = 3 s/m is unstable and kp = 2 s/m oscillates (measured
  # with 1 s joint-velocity steps, hydraulic tier, 1 kHz). kp = 0.5 s/m keeps the loop gain
  # K_p·Q_N/A_A ≈ 0.04; the integral acts as a slow position loop, K_v = K_i·Q_N/A_A ≈ 1.6 1/s,
  # far below the 2 ζ_h ω_h limit, and removes the leakage and load drift.
  kp: [0.5, 0.5, 0.5]         # s/m
  ki: [20.0, 20.0, 20.0]      # 1/m
  kd: [0.0, 0.0, 0.0]         # s²/m: off; differentiating the velocity would excite the oil spring
