# Scenario B, straight line (paper §4.2, Figs. 9–10): the tool point moves from [1, 1] m to
# [1.4, 0.7] m in the local frame, holding before and after. The paper gives no timing law;
# this one is a lab path planner's: a trapezoidal velocity profile (constant speed, short
# constant-acceleration ramps). Each ramp kicks the payload (3.3° for a tool point on the
# reference), and the speed is chosen so that the stop ramp's swing adds to the start ramp's:
# the time between the ramps' midpoints, 0.5 m / 0.1577 m/s = 3.17 s, is 2.5 periods of the
# 0.788 Hz swing (docs/model.md §12), so without compensation the payload keeps swinging
# after the move (6.56° measured, seeds 0-4, `python baselines/reproduce_paper.py`).
# `timing: minimum_jerk` (with `ramp_time` removed) selects the earlier law, which leaves the
# uncompensated payload within ±2° (1.2° peak in 5 s): nothing for the compensation to remove.
name: ScenarioB
description: "Move the tool point along the straight line from [1.0, 1.0] m to [1.4, 0.7] m at 0.158 m/s (trapezoidal velocity profile, 0.3 s ramps) with the payload at rest at the start; tests the paper's claim that compensation reduces the payload swing's peak and its settling time into ±2° while the line is tracked within 5 mm RMS."
primary_metric: rms_payload_error  # RMS payload distance from its rest position below the reference: the line followed with the payload still (the zero action, which does not move, scores worst)
duration: 20.0                # s: 2 s hold, 3.47 s move, 14.5 s hold to let the payload settle
reference:
  kind: line
  start: [1.0, 1.0]           # m
  end: [1.4, 0.7]             # m; 0.5 m
  hold_before: 2.0            # s
  move_duration: 3.47         # s: ramp + 0.5 m / speed; speed 0.5 / (3.47 − 0.3) = 0.1577 m/s,
                              # within the 0.4 m/s of the tool-point command (analytic.yaml)
  timing: trapezoidal
  ramp_time: 0.3              # s: 0.53 m/s² ramps, under a quarter of the swing period
initial:
  tool_point: [1.0, 1.0]
  pendulum_angle: 0.0
  pendulum_angle_spread: 0.0
  pendulum_rate: 0.0
heave:
  kind: still
metrics:
  residual_from: 5.47         # s: the end of the move (hold_before + move_duration)
