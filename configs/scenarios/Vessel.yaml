# Vessel (beyond the paper): the platform reproduces the surge, heave and pitch of a 40 m
# workboat (configs/vessels/workboat.yaml, parametric RAOs) in a JONSWAP head sea, all three
# scaled by one factor into the Stewart platform's limits (rig.platform; docs/model.md §7.2).
# A new id next to HeaveCrane-SeaState-v0, which stays pure heave (docs/model.md §7.4): the
# heave-only ids keep their observation layout and results, and this one adds the MRU's
# measured surge and pitch to the observation.
name: Vessel
description: "Hold the tool point and the payload at global [1.0, 1.0] m, payload starting at rest, while the platform surges, heaves and pitches as a vessel in irregular head seas; beyond the paper, it tests whether compensating the measured platform pose (MRU heave, surge and pitch) in the reference and damping the swing the vessel excites keep the payload where it should hang in the global frame."
primary_metric: rms_payload_error  # RMS distance of the payload from where it hangs at rest below
                                   # the global reference: the pose map (tool point) and the
                                   # swing damping (payload) together; the zero action, which
                                   # does not compensate, scores worst
duration: 60.0                # s
reference:
  kind: hold
  start: [1.0, 1.0]           # m, global frame
initial:
  tool_point: [1.0, 1.0]
  pendulum_angle: 0.0
  pendulum_angle_spread: 0.0
  pendulum_rate: 0.0
heave:
  kind: vessel
  vessel: workboat
  hs: [0.5, 2.0]              # m, full-scale sea drawn per episode (then scaled into the platform)
  tp: [5.0, 9.0]              # s
  gamma: 3.3                  # JONSWAP peak enhancement, North Sea mean (Hasselmann et al. 1973)
  n_components: 64
