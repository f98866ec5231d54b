# The model-based reference controller `lqr-kf` (heave_gym.controllers.LQRKFController,
# docs/model.md §11.3): in x, a full-state discrete LQR on (tool-point error e, its rate ė, q4, q̇4)
# with the horizontal tool-point acceleration as input, integrated into the velocity command;
# the pendulum state comes from a steady-state Kalman filter on the measured angle and rate.
# In y it is analytic.yaml's tracking law. Designed on the task's design rig (the nominal rig,
# or the user's own `params`), never on a randomised or split plant. SI units.

lqr:                          # Bryson's rule: Q = diag(1/e_max², 1/ė_max², 1/q4_max², 1/q̇4_max²),
                              # R = 1/a_max², on the model discretised at the control period
  error_max: 0.04             # m: acceptable tool-point error. Measured on scenario A (seeds
                              # 1000-1009, nominal / randomised residual q4): 0.05 m 0.075° /
                              # 0.075°, RMS error 20.2 mm; 0.04 m 0.078° / 0.081°, 19.1 mm;
                              # 0.03 m 0.083° / 0.10°, 17.6 mm: tighter tracks better and damps
                              # the randomised swing less
  error_rate_max: 0.2         # m/s: acceptable tool-point speed, half the action's 0.4 m/s
  angle_max: 0.03             # rad (1.7°), inside the 2° settling band. A, randomised, seeds
                              # 1000-1009, error_max 0.05: 0.05 rad leaves 0.12° residual q4 (0.22° worst seed),
                              # 0.03 rad 0.075° (0.095°); settling 2.6 s -> 1.9 s
  rate_max: 0.2               # rad/s: ≈ the rate of a 2.5° swing at the 0.79 Hz mode
  accel_max: 1.0              # m/s²: acceptable horizontal tool-point acceleration (as analytic.yaml)
  velocity_limit: 0.3         # m/s: the integrated command is held within ±this (anti-windup),
                              # as analytic.yaml's lqr.velocity_limit

kalman:                       # steady-state filter on (q4, q̇4, IMU angle bias), input the commanded
                              # acceleration; measurement noise from the design rig's sensors
                              # (imu_angle_noise, imu_rate_noise)
  accel_noise: 0.02           # m/s², std of the tool-point acceleration the model does not know
                              # (the drive's lag behind the command, the oil-spring modes). It
                              # sets the filter's bandwidth: smaller trusts the model and keeps
                              # the drive's ~10 Hz modes out of the estimate, larger follows the
                              # IMU. A, angle_max 0.05, seeds 1000-1004, residual q4 nominal / randomised: 0.5
                              # 2.5° / -, an oscillation through the oil-spring mode (as the
                              # paper's law unfiltered, analytic.yaml's filter_hz); 0.1 0.074° /
                              # 2.5°; 0.05 0.078° / 1.3° (one seed unstable); 0.02 0.080° /
                              # 0.086°; 0.01 0.081° / 0.12° (seeds 1000-1009)
  bias_drift: 1.0e-5          # rad per control period, std of the IMU bias's random walk: lets
                              # the filter learn the per-episode bias (±0.2°) within a few swings
                              # so the LQR does not hold a tool-point offset against it
