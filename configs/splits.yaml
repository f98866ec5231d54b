# Robustness splits (docs/protocol.md §5): named evaluation sets. Every policy, the analytic
# baseline included, is evaluated on each split the benchmark is given
# (`heave-gym benchmark --splits nominal randomized ood`; default nominal only).
# `env`: env arguments laid over a policy's own (an agent's training settings), mappings
# merged key by key; `scenarios`: further arguments for one scenario only; `plant`: rig
# parameters (path: value, SI) of the simulated plant only, applied as point ranges of the
# randomisation so the controllers' design rig (the env's `params`) never changes.
nominal:
  description: "the nominal rig of configs/rig/nominal.yaml, no randomisation"
  env:
    randomize: false
randomized:
  description: "the rig drawn per episode from DEFAULT_RANDOMIZATION (envs/randomization.py): payload mass, length and damping, bulk modulus, valve flow, friction, link masses, J_C, spool bandwidth and sensor latencies"
  env:
    randomize: true
ood:
  description: "out of distribution: a payload of 3.5 kg (the randomisation draws 1.5-2.5 kg), valve-command and MRU latencies twice the randomisation's largest, and on SeaState Hs 0.4-0.6 m drawn (the scenario draws 0.1-0.4 m), which the scenario scales into the platform's ±0.30 m stroke: the peak heave then reaches the stroke's 0.30 m, not a proportionally higher sea; no randomisation. The controllers stay designed for the nominal rig (analytic-oracle is redesigned for this plant)"
  env:
    randomize: false
  plant:                               # the simulated rig only; the design rig stays nominal
    pendulum.mass: 3.5                 # kg; DEFAULT_RANDOMIZATION's pendulum.mass ends at 2.5
    sensors.valve_command_latency: 4.0e-3  # s; the randomisation's largest is 2 ms
    sensors.mru_latency: 20.0e-3       # s; the randomisation's largest is 10 ms
  scenarios:
    SeaState:
      scenario_overrides:
        heave:
          hs: [0.4, 0.6]               # m; the scenario draws 0.1-0.4 m (scaled into the stroke)
# Friction sensitivity (issue 27, docs/model.md §10.4): the rig at the stacked ends of
# FRICTION_ENVELOPE (envs/randomization.py, which a test holds these values to), every seal-friction
# and valve-null value assumed in configs/rig/nominal.yaml at its plausible low or high end on all
# three cylinders, in the simulated plant only (the controllers stay designed for the nominal
# rig); no randomisation. A conclusion that holds on nominal but not here rests on the
# assumed friction.
friction-low:
  description: "friction envelope, low end (docs/model.md §10.4): F_C 25 N, F_S/F_C 1.1, v_s 1 mm/s, F_v 500 N s/m, sigma0 5e5 N/m, sigma1 300 N s/m, null leakage 0.05 L/min, hysteresis 0.05 %, threshold 0.01 %; no randomisation"
  env:
    randomize: false
  plant:                               # every cylinder; the design rig stays nominal
    cylinders.*.coulomb_friction: 25.0
    cylinders.*.breakaway_ratio: 1.1
    cylinders.*.stribeck_velocity: 0.001
    cylinders.*.viscous_friction: 500.0
    cylinders.*.bristle_stiffness: 500000.0
    cylinders.*.bristle_damping: 300.0
    cylinders.*.null_region.leakage_flow: 8.3333e-7
    cylinders.*.null_region.hysteresis: 0.0005
    cylinders.*.null_region.threshold: 0.0001
friction-high:
  description: "friction envelope, high end (docs/model.md §10.4): F_C 200 N, F_S/F_C 2.5, v_s 20 mm/s, F_v 4000 N s/m, sigma0 3e6 N/m, sigma1 3000 N s/m, null leakage 0.3 L/min, hysteresis 0.5 %, threshold 0.2 %; no randomisation"
  env:
    randomize: false
  plant:                               # every cylinder; the design rig stays nominal
    cylinders.*.coulomb_friction: 200.0
    cylinders.*.breakaway_ratio: 2.5
    cylinders.*.stribeck_velocity: 0.02
    cylinders.*.viscous_friction: 4000.0
    cylinders.*.bristle_stiffness: 3000000.0
    cylinders.*.bristle_damping: 3000.0
    cylinders.*.null_region.leakage_flow: 5.0e-6
    cylinders.*.null_region.hysteresis: 0.005
    cylinders.*.null_region.threshold: 0.002
