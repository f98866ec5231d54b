# Scenario A, disturbance compensation (paper §4.1, Fig. 8): the tool point holds a fixed
# target while the payload, released at rest from 45°, swings. Platform still. The payload's
# largest angle is the release angle whatever the controller does, so the metrics measure the
# decay: the settling time into ±2° and the residual swing from 5 s on.
name: ScenarioA
description: "Hold the tool point at [1.0, 1.0] m while the payload released from 45° is damped; tests the paper's claim that with compensation the payload settles within ±2° in about 4 s (residual swing after 5 s below 2°) and without it swings for over 30 s."
primary_metric: residual_pendulum_angle_deg  # largest |q4| from 5 s on: the swing left after the paper's 4 s
duration: 20.0                # s; the paper's Fig. 8 spans about 20 s
reference:
  kind: hold
  start: [1.0, 1.0]           # m, global frame (= local: the platform is still)
initial:
  tool_point: [1.0, 1.0]      # m, local frame
  pendulum_angle: 0.7853981634  # rad, 45° (paper §4.1)
  pendulum_angle_spread: 0.0  # rad; half-width of a uniform draw around pendulum_angle
  pendulum_rate: 0.0          # rad/s, released at rest
heave:
  kind: still
metrics:
  residual_from: 5.0          # s: the paper's ≈ 4 s settling plus a second of margin
