# Scenario C, heave compensation (paper §4.3, Fig. 11): the platform heaves 0.15 m at 0.2 Hz
# and the tool point holds a fixed global position, so the local reference is the inverted
# platform motion (the crane sees it through the MRU). Pure heave hardly excites the payload
# (0.2 Hz heave: z̈ ≈ 2.4 % of g), so it starts swinging from 15°: the continuous disturbance
# the compensation must damp the swing under, while the hinge's light friction alone leaves
# it swinging for the whole episode.
name: ScenarioC
description: "Hold the tool point at global [1.0, 1.0] m while the platform heaves 0.15 m at 0.2 Hz and the payload starts swinging from 15°; tests the paper's claim that compensation removes the pendulum oscillation under continuous disturbance (with it: settled into ±2° within 5 s, RMS angle over the last 20 s within 0.5°; without: above 2°) while the global tool point is held within 5 mm RMS after the first 2 s."
primary_metric: rms_payload_error  # RMS payload distance from its rest position below the global reference: sees the damping and the heave compensation; the residual RMS q4 sits at a floor set by the drive (issue 28)
duration: 30.0                # s: six heave periods
reference:
  kind: hold
  start: [1.0, 1.0]           # m, global frame
initial:
  tool_point: [1.0, 1.0]      # local at t = 0, where z = 0
  pendulum_angle: 0.2617993878  # rad, 15°, released at rest
  pendulum_angle_spread: 0.0
  pendulum_rate: 0.0
heave:
  kind: sine
  amplitude: 0.15             # m (paper §4.3)
  frequency: 0.2              # Hz (paper §4.3)
  phase: 0.0                  # rad
metrics:
  tracking_from: 2.0          # s: the global error is counted after the first 2 s
  residual_from: 10.0         # s: the last 20 s
