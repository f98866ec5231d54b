# Inner control layers that run at the physics rate inside the compiled kernel (docs/model.md §9,
# layers 3 and 4): redundancy resolution and the valve feed-forward + PID. The env's
# `joint_velocity` and `toolpoint_velocity` action modes use them, and so does the analytic
# controller. SI units.

joint_velocity_limits: [0.30, 0.40, 0.12]
  # rad/s, rad/s, m/s: symmetric limits v^U = -v^L per joint. They weight the pseudo-inverse
  # (eq. 10) and scale the joint-velocity action. Since the issue-11 bores (25/16, 20/12 mm) the
  # boom and knuckle valves give 2.6x more joint speed: at full opening, lifting the nominal
  # pose's load and at the largest moment arm, about 1.27 rad/s (boom) and 1.5 rad/s (knuckle);
  # the telescope's 0.13 m/s is unchanged. The limits at 60 % of that, [0.77, 1.02, 0.12], move
  # the heave compensation from the telescope to the boom and knuckle and double scenario C's
  # payload angle (RMS 0.146 vs 0.072 deg, error 2.06 vs 1.61 mm; analytic baseline, seeds 0-2),
  # so the boom and knuckle keep their earlier, lower values as weights: a quarter of what their
  # valves give, which leaves them headroom for the servo.

nullspace_gain: 0.05
  # k_h (1/s) in q̇0 = -k_h W⁻¹ ∂h/∂q (eq. 13 with the sign that lowers h, in the metric of the
  # weighted pseudo-inverse): slow self-motion, well below the 7 Hz boom oil spring, so it never
  # competes with tracking. 0.5 gave 0.13 m/s of telescope self-motion at scenario A's start
  # pose, above its 0.12 m/s limit.

min_pressure_drop: 3.5e5
  # Pa: the feed-forward (eq. 19) divides by √|Δp|; below 10 % of dp_N it uses this value, so a
  # chamber near supply or tank pressure cannot demand an unbounded opening.

pid:                          # on the cylinder-velocity error (m/s) -> spool opening (-)
  # The feed-forward (eq. 19) tracks a joint-velocity step; the PID removes the drift that load
  # pressure, leakage and the valve's null region leave. Measured on the hydraulic tier at
  # 1 kHz with the drive's sensing (quantised encoders, filtered-difference rates, latencies)
  # and the LuGre seals, after a 0.5 s joint-velocity step, RMS rate 2.5-3 s after release over
  # 0.1-0.6 s after (tests/test_controller.py, nominal / least damped randomisation corner):
  # K_i = 10 alone 0.009 / 0.012 (boom); with K_i = 20, K_p = 0.5 s/m still rings at the corner
  # (0.71), K_p = 1 s/m grows there (2.4) and K_p = 3 s/m at nominal (1.8); K_d = 0.001 s²/m
  # rings on at nominal (0.25). On the paper's scenarios (analytic baseline, seeds 0-2, RMS
  # error B / C): K_i = 5 2.78 / 1.78 mm, K_i = 10 2.52 / 1.61 mm, K_i = 20 2.78 / 1.44 mm with B's peak angle
  # up 17 %; K_p = 0.2 and 0.5 s/m with K_i = 10 2.71 / 1.57 and 3.17 / 1.50 mm (B worse) and
  # with K_i = 20 scenario A no longer settles into 2 deg; K_d = 0.001 2.60 / 1.51 mm. The
  # proportional and derivative terms act on a rate differentiated from quantised encoders
  # behind their latency, so they add noise at the oil-spring frequencies; they stay off. The
  # integral acts as a slow position loop, K_v = K_i Q_N / A_A ≈ 1.7 1/s on the boom, 2.1 on
  # the knuckle.
  kp: [0.0, 0.0, 0.0]         # s/m
  ki: [10.0, 10.0, 10.0]      # 1/m
  kd: [0.0, 0.0, 0.0]         # s²/m

pressure_feedback:            # dynamic pressure feedback at the physics rate (docs/model.md §9.4)
  # u -= k_pf · HP(p_L), p_L = p_A − (A_B/A_A) p_B from the drive's chamber transmitters (delayed,
  # quantised, noisy as the drive reads them), HP a first-order high-pass. The feed-forward
  # (eq. 19) compensates the flow's pressure dependence and so cancels the valve's flow-pressure
  # coefficient K_c, which damps the oil-spring mode of a valve-controlled cylinder; this term
  # gives it back as K_c,eq = K_q k_pf (≈ 3e-13 m^3/(s Pa) on the boom, about the null leakage's
  # own K_c) above the corner, where the static load (served by the feed-forward and the
  # integral) is not fed back. Measured (issue 27; analytic baseline, scenario A, seeds
  # 1000-1001, residual swing): with F_C and F_v x0.25 the boom's sliding oil spring (≈ 5 Hz)
  # closes a limit cycle through the LQR loop without it (6.02 deg); boom k_pf 1e-9 leaves one
  # seed cycling (6.6 deg), 2e-9 0.15 deg, 3e-9 0.15 deg, 1e-8 0.12 deg. At nominal friction the
  # term costs a little swing (C 0.086 -> 0.092 deg at 3e-9, 0.109 at 1e-8 on all three, 0.16 at
  # 3e-8), so the boom alone gets 3e-9: its mode is the one that slides into the LQR's band. The
  # knuckle's and telescope's modes (26 Hz and up) are where the spool's lag and the 2 ms of
  # sensing and command latency turn the term reactive; they keep 0.
  gain: [3.0e-9, 0.0, 0.0]    # 1/Pa: spool fraction per Pa of high-passed load pressure
  corner_hz: 1.0              # Hz: above the 0.1-0.2 Hz heave, below the 5-7 Hz boom mode
