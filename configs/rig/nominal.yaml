# Nominal rig of heave_gym: a down-scaled loader crane on a Stewart platform (docs/model.md §10).
# Every value is SI (m, kg, s, rad, Pa, m^3/s, N). The source paper gives no numbers, so each
# value is assumed; the comment says where it comes from or why it was chosen.
# Overrides (a nested dict or a YAML file) are merged onto this file; unknown keys are errors.

gravity: 9.81                 # m/s^2, standard gravity

links:
  boom:                       # link 1, joint 1 to joint 2
    length: 0.9               # L1, docs/model.md §10.1
    mass: 9.0                 # docs/model.md §10.1 (≈ 9 kg)
    com: 0.45                 # m from joint 1: mid-link (docs/model.md §10.1)
    inertia: 0.6075           # kg m^2 about the CoM: slender rod m L^2 / 12
  knuckle:                    # link 2, the telescope's outer tube, from joint 2
    length: 0.5               # L2 (telescope retracted), docs/model.md §10.1
    mass: 5.0                 # docs/model.md §10.1 (≈ 5 kg)
    com: 0.25                 # m from joint 2: mid-link
    inertia: 0.1041667        # slender rod 5 * 0.5^2 / 12
  telescope:                  # link 3, the inner beam; its tip is the tool point P
    length: 0.6               # assumed: 0.5 m stroke plus 0.1 m overlap kept inside link 2
    mass: 3.0                 # docs/model.md §10.1 (≈ 3 kg)
    com_from_tip: 0.3         # m back from P: mid-link
    inertia: 0.09             # slender rod 3 * 0.6^2 / 12

pendulum:                     # link 4, hung at P, unactuated (q4 from the downward vertical)
  mass: 2.0                   # m_C, docs/model.md §10.1
  length: 0.3                 # L_C, P to the payload CoM, docs/model.md §10.1
  inertia: 0.06               # J_C about the CoM; J_P = J_C + m_C L_C^2 = 0.24 -> f = 0.79 Hz
  damping: 0.02               # b, N m s/rad, docs/model.md §10.1 (light hinge friction)

joint_limits:                 # mechanical limits [lower, upper]
  q1: [0.0, 1.5707963268]     # rad, 0..90 deg, docs/model.md §10.1
  q2: [0.0, 2.0071286398]     # rad, 0..115 deg, docs/model.md §10.1
  q3: [0.0, 0.5]              # m, docs/model.md §10.1

hydraulics:
  supply_pressure: 7.0e6      # p_S, 7 MPa (issue 11 sizing, docs/model.md §10.2): with the
                              # 25/16 and 20/12 mm bores below, holding the boom takes 22.5 %
                              # and the knuckle 23.8 % of p_S times the pushing/pulling area at
                              # the nominal pose [1.0, 1.0] m (was 6.2 % and 6.8 % at 10 MPa
                              # with 40/25 and 32/20 mm): the load pressure matters, as on a
                              # real crane sized for its load (tests/test_valve_null.py)
  tank_pressure: 2.0e5        # p_T, 0.2 MPa return-line back pressure (docs/model.md §10.2)
  relief_pressure: 1.2e7      # 12 MPa, ideal relief valve on each chamber (docs/model.md §10.2)
  bulk_modulus: 8.0e8         # beta_eff, mineral oil with hoses and some air (docs/model.md §10.2)
  laminar_pressure: 1.0e5     # Pa; below this pressure drop the orifice law turns laminar
                              # (smooth), as real orifices do; it keeps the flow derivative
                              # finite at zero drop (1 % of supply, assumed)

valve:                        # servo valve spool dynamics, shared by the three valves
  natural_frequency: 251.327  # omega_v = 2 pi 40 rad/s (docs/model.md §10.2)
  damping_ratio: 0.7          # zeta_v (docs/model.md §10.2)

# Cylinder pins (law of cosines): one pin on the proximal body at distance `pin_base` from the
# joint, one on the driven link at `pin_link`; the angle between the two pin rays is
# angle_offset + q. Pins are chosen so that each stroke covers its joint range with a moment arm
# >= 40 mm throughout (checked by the tests); closed length and stroke leave a 0.5 mm clearance at
# each joint limit, where the end stops sit.
cylinders:
  boom:                       # drives q1 (joint 1)
    bore: 0.025               # ISO 3320 bore/rod pair 25/16 mm (issue 11 sizing, see p_S);
    rod: 0.016                # was 40/25 mm (docs/model.md §10.2)
    pin_base: 0.30            # assumed: pin on the crane base, 0.30 m from joint 1
    pin_link: 0.15            # assumed: pin on the boom, 0.15 m from joint 1
    angle_offset: 0.7853981634  # 45 deg: the pin angle spans 45..135 deg, arm 76..149 mm
    closed_length: 0.2205     # m; l(q1 = 0) = 0.22100
    stroke: 0.1995            # m; l(q1 = 90 deg) = 0.41970
    dead_volume_a: 1.0e-4     # m^3, hoses and ports (docs/model.md §10.2)
    dead_volume_b: 1.0e-4
    leakage: 2.0e-14          # m^3/(s Pa) piston-seal leakage A -> B (assumed: 0.006 L/min at
                              # 5 MPa, a worn servo-cylinder seal; closed valves let the boom
                              # creep about 1 mm/s at its holding pressure)
    coulomb_friction: 100.0   # N, assumed (docs/model.md §10.2): no published value found
    viscous_friction: 2000.0  # N s/m, assumed (docs/model.md §10.2): no published value found
    # LuGre seal friction (docs/model.md §3.5; values and sources in §10.2). No published,
    # identified value of F_S/F_C, v_s, sigma0 or sigma1 for a hydraulic cylinder was found in
    # the stored references: the cylinder friction studies there ("Effect of friction model on
    # simulation of hydraulic actuator", Proc. IMechE I, 2014; Owen 2001, UBC thesis; Bonchis,
    # Ha, Corke & Rye; Hvoldal & Olesen 2011, Aalborg thesis; Qin et al. 2023, PLoS ONE 18) were
    # held only as title pages or abstracts, without their parameter tables, and Yanada &
    # Sekikawa 2008 (Mechatronics 18) and Tran, Hafizah & Yanada 2012 (Mechatronics 22) not at
    # all. So none of these values is copied or scaled from a measurement; each is assumed, for
    # the reason beside it (docs/model.md §10.2 lists what was searched).
    breakaway_ratio: 1.5      # F_S / F_C: F_S = 150 N. Assumed: the ratio of the example
                              # parameters of the LuGre paper itself (Canudas de Wit et al.
                              # 1995: F_C = 1 N, F_S = 1.5 N, as public implementations
                              # reproduce them; the paper's text was not in a stored copy), a
                              # generic servo, not a cylinder
    stribeck_velocity: 0.005  # m/s, v_s. Assumed: no published cylinder value found; 5× the
                              # 1 mm/s of the LuGre paper's example set: the Stribeck drop is
                              # over (g within 1 % of F_C) by 10 mm/s, below the 10-47 mm/s
                              # peak piston speeds of scenarios A-C, so each reversal crosses it
    bristle_stiffness: 1.5e6  # N/m, sigma0. Assumed (design): 0.1 mm presliding at F_S (an
                              # elastomer seal's deflection); telescope stick mode
                              # h|lambda| ≈ 1.02 at 1 kHz
    bristle_damping: 1000.0   # N s/m, sigma1. Assumed (design): ζ ≈ 0.18 on the telescope;
                              # below F_v / (F_S/F_C - 1), so the law stays dissipative
    valve_nominal_flow: 8.3333e-5     # Q_N = 5 L/min at dp_N per land: assumed, not a size of
                              # the cited 4WRPEH 6 series (its ordering code lists 4, 12, 24
                              # and 40 L/min at 35 bar per edge); it stands for the boom's
                              # valve between the 4 and 12 L/min sizes, whose margins it keeps
                              # (docs/model.md §10.2)
    valve_nominal_pressure_drop: 3.5e6  # dp_N (docs/model.md §10.2)
    null_region:              # Bosch Rexroth 4WRPEH 6 (data sheet RE 29121, editions 2019-02
                              # and 2022-08, p. 1-2: direct operated, control spool and sleeve
                              # in servo quality, rated flow 4 l/min at 35 bar per control edge,
                              # "high response sensitivity and little hysteresis"). The stored
                              # copies end before its "Technical data" (p. 5-8), so the leakage,
                              # hysteresis and threshold below are not confirmed from it
                              # (docs/model.md §3.2 says what was searched)
      leakage_flow: 2.5e-6    # m^3/s = 0.15 L/min P->T at null, ports blocked, at 100 bar:
                              # assumed at the level of servo-quality zero-lap valves of this
                              # size, not confirmed (RE 29121's figure not in a stored copy).
                              # Laminar through the spool-sleeve clearance (docs/model.md §3.2)
      leakage_pressure: 1.0e7 # Pa, the 100 bar at which the leakage above is stated
      leakage_closing_travel: 0.03  # fraction of stroke over which the clearance leakage closes:
                              # assumed (it gives way to the metering flow within a few % of
                              # travel on zero-lap spools); no published value found
      overlap: 0.0            # zero-lap spool (RE 29121's servo-quality spools; assumed zero)
      hysteresis: 0.002       # 0.2 % of the command: assumed, RE 29121's "Technical data" not in
                              # a stored copy; not confirmed
      threshold: 0.0005       # 0.05 %: assumed, not confirmed from RE 29121; inside the "< 0.1 %"
                              # a reseller's listing of a Moog D661-5628C gives (a two-stage
                              # 20 l/min servo valve, the nearest figure found)
      bias: 0.0               # factory-zeroed null; drawn per episode in randomisation
  knuckle:                    # drives q2 (joint 2)
    bore: 0.020               # ISO 3320 bore/rod pair 20/12 mm (issue 11 sizing, see p_S);
    rod: 0.012                # was 32/20 mm
    pin_base: 0.25            # assumed: pin on the boom, 0.25 m from joint 2
    pin_link: 0.12            # assumed: pin on link 2, 0.12 m from joint 2
    angle_offset: 0.5672320069  # 32.5 deg: pin angle 32.5..147.5 deg, arm 45..120 mm
    closed_length: 0.1617     # l(q2 = 0) = 0.16220
    stroke: 0.1959            # l(q2 = 115 deg) = 0.35710
    dead_volume_a: 1.0e-4
    dead_volume_b: 1.0e-4
    leakage: 2.0e-14
    coulomb_friction: 100.0
    viscous_friction: 2000.0
    breakaway_ratio: 1.5
    stribeck_velocity: 0.005
    bristle_stiffness: 1.5e6
    bristle_damping: 1000.0
    valve_nominal_flow: 6.6667e-5     # 4 L/min (docs/model.md §10.2)
    valve_nominal_pressure_drop: 3.5e6
    null_region:              # the boom's valve type (see there), same null region
      leakage_flow: 2.5e-6
      leakage_pressure: 1.0e7
      leakage_closing_travel: 0.03
      overlap: 0.0
      hysteresis: 0.002
      threshold: 0.0005
      bias: 0.0
  telescope:                  # drives q3 directly (moment arm 1)
    bore: 0.025
    rod: 0.016
    pin_base: 0.0             # unused for the prismatic joint
    pin_link: 0.0
    angle_offset: 0.0
    closed_length: -0.0005    # cylinder extension x = q3 - closed_length
    stroke: 0.501
    dead_volume_a: 1.0e-4
    dead_volume_b: 1.0e-4
    leakage: 2.0e-14
    coulomb_friction: 100.0
    viscous_friction: 2000.0
    breakaway_ratio: 1.5
    stribeck_velocity: 0.005
    bristle_stiffness: 1.5e6
    bristle_damping: 1000.0
    valve_nominal_flow: 6.6667e-5     # 4 L/min (docs/model.md §10.2)
    valve_nominal_pressure_drop: 3.5e6
    null_region:              # the boom's valve type (see there), same null region
      leakage_flow: 2.5e-6
      leakage_pressure: 1.0e7
      leakage_closing_travel: 0.03
      overlap: 0.0
      hysteresis: 0.002
      threshold: 0.0005
      bias: 0.0

friction:
  model: lugre                # stick-slip LuGre law with the Stribeck effect (docs/model.md §3.5);
                              # "tanh" selects the earlier smoothed Coulomb + viscous law
  stribeck_exponent: 2.0      # delta: Gaussian Stribeck curve (Canudas de Wit et al. 1995, IEEE
                              # TAC 40(3); Armstrong-Helouvry 1991)
  coulomb_velocity: 0.05      # m/s; tanh smoothing of Coulomb friction. Its slope F_c/v_s is the
                              # stiffest mode of the model (light telescope, ~3.5 kg effective):
                              # 0.05 m/s gives h|lambda| ≈ 1.05 at 1 kHz (RK4 limit 2.78), room
                              # for randomised rigs; 0.01 m/s would be unstable below 2 kHz
                              # (h|lambda| = 4.7 at 1 kHz). Measured by benchmarks/stiffness.py

end_stops:                    # mechanical stops at the joint limits, spring-dampers in joint space
  # They act on the joint, not on the cylinder: a stop at the cylinder's stroke end loses its
  # grip on the joint as the moment arm shrinks, and a knuckle pushed past its limit could fold
  # over centre. The cylinder strokes cover the joint ranges with 0.5 mm to spare, so the
  # joints meet these stops first.
  revolute_stiffness: 5.0e5   # N m/rad: 0.7 mrad of overrun against the knuckle's full
                              # pressure torque (≈ 360 N m); ω ≈ 580 rad/s on link 2, h ω ≈ 0.6
  revolute_damping: 500.0     # N m s/rad: about 0.3 of critical on link 2 (≈ 1.5 kg m²)
  prismatic_stiffness: 2.0e6  # N/m (telescope; ω ≈ 760 rad/s on the ≈ 3.5 kg beam)
  prismatic_damping: 2.0e3    # N s/m: about 0.4 of critical on the telescope

kinematic:                    # the fast "kinematic" model tier (docs/model.md §5)
  velocity_lag: 0.035         # s, first-order lag of joint velocity behind the valve's
                              # steady-state velocity: matches the hydraulic tier's rise to 63 %
                              # of the boom's velocity after a valve step from holding (0.044 s
                              # for 2-5 % steps with the issue-11 sizing, null region and LuGre
                              # seals; the kinematic tier's spool adds 9 ms to the lag); the
                              # knuckle rises in 0.024 s, the telescope in 0.013-0.04 s

platform:
  heave_limit: 0.30           # m, E-Motion 1500 class Stewart platform (docs/model.md §10.1)
  surge_limit: 0.25           # m, the same platform's surge (assumed: no datasheet figure found;
                              # of the order of its heave, as for 6-DOF platforms of its class)
  pitch_limit: 0.26           # rad = 15 deg, its pitch (assumed, likewise)

sensors:
  encoder_resolution: 1.5339808e-4   # rad per count: 4 * 10240 counts/rev quadrature (assumed)
  encoder_velocity_noise: 2.0e-3     # rad/s, std of the drive's velocity estimate (assumed)
  potentiometer_noise: 2.0e-4        # m, std (0.04 % of 0.5 m, assumed)
  potentiometer_velocity_noise: 2.0e-3  # m/s
  imu_angle_noise: 1.7e-3            # rad, std (0.1 deg, assumed)
  imu_rate_noise: 5.0e-3             # rad/s, std (gyro white noise, assumed)
  imu_bias_max: 3.5e-3               # rad; a per-episode angle bias drawn in +-0.2 deg (assumed)
  pressure_noise: 2.0e4              # Pa, std (0.1 % of a 20 MPa transducer, assumed)
  mru_heave_noise: 5.0e-3            # m, std (typical MRU heave accuracy 5 cm or 5 %, scaled)
  mru_heave_rate_noise: 5.0e-3       # m/s, std
  mru_surge_noise: 5.0e-3            # m, std (as the heave: the same MRU's linear motions)
  mru_surge_rate_noise: 5.0e-3       # m/s, std
  mru_pitch_noise: 3.5e-4            # rad, std (0.02 deg: Kongsberg Seatex MRU 5, roll and pitch
                                     # accuracy 0.02 deg RMS)
  mru_pitch_rate_noise: 1.0e-3       # rad/s, std (assumed)
  # --- latency and the inner loops' sensing (docs/model.md §8). The drive reads the
  # joints, rates and pressures through these; every value at 0 gives ideal, undelayed sensing.
  # Delays are read between physics steps (linearly interpolated), at most 30 steps; the MRU's
  # heave is delayed exactly (it is analytic in time).
  encoder_latency: 1.0e-3            # s: one 1 ms EtherCAT cycle from sampling to the drive's
                                     # computation (SEW-Eurodrive, EtherCAT manual, "devices
                                     # with a basic cycle of 1 ms"); the encoder itself adds µs
  pressure_latency: 1.0e-3           # s: HYDAC HDA 4700 transmitter, rise time <= 1.5 ms
                                     # (HYDAC Electronic, HDA 4000 operating instructions 2014,
                                     # technical data), ≈ 0.7 ms first-order time constant,
                                     # taken as one 1 ms step of pure delay
  imu_latency: 2.0e-3                # s: Xsens MTi 10/100-series, 0.69 ms from the last sample
                                     # plus 1.19 ms of its low-pass filters (Xsens knowledge base,
                                     # "Timing of data streams onboard the MTi", and
                                     # "ClockSync and StartSampling"); observation only
  mru_latency: 5.0e-3                # s: mean age of a 100 Hz MRU output (Kongsberg Seatex
                                     # MRU 5: data output up to 100 Hz); no datasheet latency
                                     # figure was found, so half a sample period (assumed);
                                     # observation only
  valve_command_latency: 1.0e-3      # s: the spool command written in one 1 ms EtherCAT cycle
                                     # reaches the valve electronics in the next (SEW-Eurodrive,
                                     # EtherCAT manual, 1 ms basic cycle)
  linear_transducer_resolution: 2.0e-6  # m per count: MTS Temposonics R-Series SSI, resolution
                                     # "up to 0.002 mm" (MTS product specification, SSI output)
  pressure_resolution: 6.1e3         # Pa per count: a 12-bit converter over the 0-25 MPa span
                                     # of a 250 bar HDA 4700 (the converter is assumed)
  velocity_filter_cutoff: 20.0       # Hz, first-order filter on the difference quotient of the
                                     # quantised joints: the boom encoder's count (1.5e-4 rad)
                                     # gives ≈ 1.4e-3 rad/s of rate noise through it, as small as
                                     # the drive noise above, while it lags the 0.2 Hz heave by
                                     # 0.6 deg and a 2 Hz motion by 6 deg

workspace:                    # targets the rig must hold with margin to every joint limit
  targets:                    # local frame, m: the paper's line ends and the extremes of
    - [1.0, 1.0]              #   scenario C's local reference (global [1, 1] -/+ 0.15 m heave)
    - [1.4, 0.7]
    - [1.0, 0.85]
    - [1.0, 1.15]
  margin: 0.2                 # fraction of each joint range kept free at both ends
