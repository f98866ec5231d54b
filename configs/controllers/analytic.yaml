# The paper's analytic controller (DESIGN.md §4, layers 1–2): tool-point tracking and the LQR
# pendulum damping added to the velocity reference. Layers 3–4 (redundancy, valve feed-forward
# + PID) are in servo.yaml, shared with the env's inner loops. SI units.

tracking:                     # ẋ_cmd = ẋ_ref + K_p (x_ref − x) + K_d (ẋ_ref − ẋ)
  kp: 3.0                     # 1/s: 0.5 Hz position bandwidth, below the payload's 0.79 Hz so
                              # the position loop does not fight the pendulum damping
  kd: 0.0                     # -: off; the tool-point velocity from encoders is noisy

lqr:                          # eq. 27–32, Bryson's rule: Q = diag(1/q4_max², 1/q4d_max²), R = 1/a_max²
  angle_max: 0.1              # rad: acceptable payload angle
  rate_max: 0.5               # rad/s: acceptable payload rate
  accel_max: 1.0              # m/s²: acceptable horizontal tool-point acceleration
  velocity_limit: 0.3         # m/s: the integrated LQR term ∫ i_ss dt is held within ±this,
                              # the tool-point speed the crane can give (anti-windup)

toolpoint_speed_limit: 0.4    # m/s: scale of the env's tool-point-velocity action (|a| = 1)
residual_speed_limit: 0.1     # m/s: scale of the env's residual action
