# A 40 m offshore workboat in head seas, zero speed: the RAOs of heave_gym.model.platform.
# VesselRAO (docs/model.md §7.2, eq. P1-P3). PARAMETRIC, not a measured table: no published
# surge/heave/pitch RAO table of a supply vessel could be obtained for this project, so the
# RAOs are the closed forms of a box-shaped hull: the hull-length averages sin(kL/2)/(kL/2)
# (heave) and 3 (sin x - x cos x)/x^3, x = kL/2 (pitch) of J. J. Jensen, A. E. Mansour and
# A. S. Olsen, "Estimation of ship motions using closed-form expressions", Ocean Engineering 31
# (2004) 61-85 (their heave and pitch transfer functions at zero speed in head seas, without
# the draught's Smith factor), times a one-degree-of-freedom resonance with the natural periods
# and damping ratios below (assumed, typical of a vessel of this length); surge is the wave's
# horizontal particle motion averaged over the length (assumed).
name: workboat
source: "parametric closed forms (Jensen, Mansour and Olsen 2004, box-shaped hull, head seas); natural periods and damping assumed"
length: 40.0          # m, hull length L
heave_period: 5.0     # s, heave natural period (assumed)
heave_damping: 0.25   # -, heave damping ratio at resonance (assumed)
pitch_period: 4.5     # s, pitch natural period (assumed)
pitch_damping: 0.20   # -, pitch damping ratio at resonance (assumed)
crane_x: 8.0          # m, crane base ahead of the RAO reference point (midship, waterline)
crane_z: 4.0          # m, crane base above it (deck level)
