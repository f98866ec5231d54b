# SeaState (beyond the paper): irregular JONSWAP heave with Hs and Tp drawn per episode, scaled
# into the platform's ±0.30 m stroke, and a random start angle of the payload.
name: SeaState
description: "Hold the tool point at global [1.0, 1.0] m in irregular JONSWAP heave (pure heave, the paper's platform) with a payload released from up to 20°; beyond the paper, it tests whether the compensation removes the swing under a continuous irregular disturbance: the RMS payload error (where the payload is, against where it would hang at rest below the reference) is what the swing and the tool point's drift leave under the sea. Any realisation whose heave would leave the platform's ±0.30 m stroke is scaled down (never clipped) until its peak is 0.30 m, so a larger Hs gives a steeper-looking spectrum shape but not a larger heave: from Hs ≈ 0.6 m on every episode's peak heave is the same 0.30 m."
primary_metric: rms_payload_error  # RMS payload distance from its rest position below the
                                   # global reference: where the payload is, which the swing
                                   # angle alone (at a floor set by the drive) no longer tells
duration: 60.0                # s
reference:
  kind: hold
  start: [1.0, 1.0]
initial:
  tool_point: [1.0, 1.0]
  pendulum_angle: 0.0
  pendulum_angle_spread: 0.35 # rad: start angle uniform in ±20°
  pendulum_rate: 0.0
metrics:
  residual_from: 20.0         # s: the compensated release settles in a few seconds (scenario A:
                              # 3.5 s); damped by the hinge alone (time constant 2 J_P / b =
                              # 24 s) the uncompensated one keeps e^(-20/24) = 43 % by then
heave:
  kind: jonswap
  hs: [0.1, 0.4]              # m, drawn uniformly per episode (model-basin scale of the rig)
  tp: [4.0, 8.0]              # s, drawn uniformly per episode (0.12–0.25 Hz peak, around the
                              # paper's 0.2 Hz)
  gamma: 3.3                  # JONSWAP peak enhancement, North Sea mean (Hasselmann et al. 1973)
  n_components: 64            # sines in the realisation: enough for the spectrum's shape, cheap
                              # for the kernel's per-sub-step z̈
