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
  description: "out of distribution: a payload of 3.5 kg (the randomisation draws 1.5-2.5 kg), valve-command and MRU latencies twice the randomisation's largest, and on SeaState Hs 0.4-0.6 m (the scenario draws 0.1-0.4 m); no randomisation. The controllers stay designed for the nominal rig (analytic-oracle is redesigned for this plant)"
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
