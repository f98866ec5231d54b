# The paper's analytic controller (docs/model.md §9, layers 1–2): tool-point tracking and the LQR
# pendulum damping added to the velocity reference. Layers 3–4 (redundancy, valve feed-forward
# + PID) are in servo.yaml, shared with the env's inner loops. SI units.

tracking:                     # ẋ_cmd = ẋ_ref + K_p (x_ref − x) + K_d (ẋ_ref − ẋ)
  kp: 2.0                     # 1/s: 0.32 Hz position bandwidth, well below the payload's 0.79 Hz
                              # so the position loop does not fight the pendulum damping (3.0
                              # measured worse on scenarios A and C)
  kd: 0.0                     # -: off; the tool-point velocity from encoders is noisy

lqr:                          # eq. 27–32, Bryson's rule: Q = diag(1/q4_max², 1/q4d_max²), R = 1/a_max²
  angle_max: 1.0              # rad: acceptable payload angle. With 0.1 rad / 0.5 rad/s the gain
  rate_max: 1.0               # rad/s: acceptable payload rate     on the angle integrates the
                              # IMU's angle bias into a 0.1 m offset; these give K ≈ [-0.05,
                              # -0.99] (mostly rate damping), which settles scenario A in 3.4 s
  accel_max: 1.0              # m/s²: acceptable horizontal tool-point acceleration
  filter_hz: 1.0             # Hz, first-order low-pass on the measured angle and rate (beyond
                              # the paper): the hinge couples tool-point acceleration straight
                              # into q̈4, so unfiltered the LQR closes a loop through the
                              # oil-spring modes (7.4 Hz boom since issue 11). Measured on the
                              # plant with the valve null region and LuGre seals, seeds 0-2:
                              # unfiltered, A settles in 6.1 s (target 4 s); 1.5 Hz 3.7 s,
                              # 1.0 Hz 3.4 s (B, C alike). null: the paper's unfiltered law.
  washout_time: 0.75          # s, leak of the integrated LQR velocity, v̇ = i_ss − v/τ (beyond
                              # the paper): eq. 32's pure integral holds any offset v/K_p when the
                              # payload is at rest. Re-tuned on issue 12's scenarios (C starts
                              # swinging from 15°), baselines/reproduce_paper.py, seeds 0-4:
                              # 2.0 s returns the tool point slowly after the damping (C: 11.0 mm
                              # RMS after 2 s, target 5 mm); 0.75 s gives C 3.3 mm, A settling
                              # 3.50 s (3.36 s at 2.0 s; target 4 s), B 2.5 mm (2.7 mm), every
                              # paper target met. null: the paper's pure integral.
  velocity_limit: 0.3         # m/s: the integrated LQR term ∫ i_ss dt is held within ±this,
                              # the tool-point speed the crane can give (anti-windup)

toolpoint_speed_limit: 0.4    # m/s: scale of the env's tool-point-velocity action (|a| = 1)
residual_speed_limit: 0.05    # m/s: scale of the env's residual action (was 0.1). The size of
                              # the corrections the paper's law needs to act as lqr-kf
                              # (benchmarks/residual_scale.py, seeds 1000-1004, |Δẋ_cmd,x| in
                              # mm/s, nominal / randomised): A from 2 s on p99 33 / 40, max 38 /
                              # 53; SeaState over the episode p99 24 / 37; only A's first 2 s
                              # (lqr-kf at its 0.3 m/s limit) need more. 0.05 covers the rest
                              # and halves what a bad residual can do to its base (issue 31)
