# Rail pads and under-sleeper pads for a high-speed ballasted line, tuned under the ICE3 coach of
# configs/ice.yaml: the vehicle on a lumped ballasted track under each wheelset (pitch plane, 18 DOF:
# rail, pads, sleepers and ballast; the track irregularity between wheel and rail).
#
# Track: 60E1 rail on concrete monobloc sleepers at 0.6 m (trackopt.superstructure.rail, preset
# "ballasted": pads 200 MN/m, half sleeper 150 kg, ballast 100 MN/m per rail seat), here with viscous
# dampers of 30 kN*s/m per pad and 160 kN*s/m per half sleeper of ballast (the preset itself damps with
# loss factors, 0.25 and 1, whose dampers at 100 Hz give the template's default lumped c_pad of 275 kN*s/m).
# The values below are the equivalent lumped track under one wheelset, both rails
# (trackopt.superstructure.lumped): stiffness and damping of the 2/(beta*d) ~ 2.3 rail seats per rail that
# carry a wheel's static load, and the rail and sleeper mass weighted by the static deflection line. They
# are therefore effective values: a lumped pad stiffness of 920 MN/m is 200 MN/m per rail seat; halving it
# per seat lowers the lumped value by less than half (more seats share the load).
#
# What the lumped track leaves out: waves along the rail (the receptance's frequency dependence above the
# full-track resonance), the pinned-pinned resonance (about 1 kHz) and the coupling of neighbouring wheels
# through the rail. The sleeper-passing band and the P2 resonance are well inside its range.
name: ICE3 coach on ballasted track - rail pads and under-sleeper pads
vehicle:
  template: pitch_plane
  options: {track: ballasted}
  convention: plane model, suspension and track values = both sides (2 x per-side / per-rail value)
  parameters:
    m_c: 47800 kg
    I_c: 1957888 kg*m^2
    m_b: 3500 kg
    I_b: 1715 kg*m^2
    m_w: 1800 kg
    l_c: 8.6875 m
    l_b: 1.25 m
    k_p: 2.4 MN/m
    c_p: 20 kN*s/m
    k_s: 0.7 MN/m
    c_s: 40 kN*s/m
    k_H: 2.0 GN/m           # linearised Hertzian contact, 2 x 1.0 GN/m per wheel
    # the lumped 60E1 ballasted track under one wheelset, with the viscous dampers above
    m_rail: 125 kg
    m_sleeper: 519 kg
    k_pad: 923 MN/m
    c_pad: 104 kN*s/m
    k_ballast: 462 MN/m
    c_ballast: 554 kN*s/m
scenario:
  speed: {nominal: 300 km/h, min: 200 km/h, max: 320 km/h}
  excitations:
    # sleeper passing V/d: 92.6-148 Hz at 200-320 km/h
    - {name: sleeper passing, wavelength: 0.6 m, harmonics: [1]}
  # German low-disturbance spectrum down to its stated 0.5 m wavelength (167 Hz at 300 km/h)
  track_spectrum: {name: german_low, wavelength_max: 150 m}
design:
  # Minimise the dynamic force the leading wheelset puts into the ballast in the ground-vibration band
  # (4-80 Hz, ISO 14837-1 feelable vibration; it contains the P2 resonance, ~60 Hz) at 300 km/h, subject to
  # what a track engineer imposes:
  # * static rail deflection under the coach <= 1.2 mm (rail bending stress, fastening uplift, geometry;
  #   the elastic deflection under the static load, not a settlement);
  # * dynamic/static wheel load sigma_Q/Q0 <= 0.2 at the top speed (a P2-type limit on track damage);
  # * stable, and the car body's ride (Wb at the centre) no more than 2 % worse than the baseline.
  # There is no constraint on the sleeper-passing band (92.6-148 Hz at 200-320 km/h): this model has no
  # parametric excitation from the discrete supports (the lumped track is uniform), so it cannot show one.
  # The report lists the per-seat values behind the lumped springs (60E1 at 0.6 m), the track stiffness
  # per rail and the rail's static bending moment and most loaded seat force under a wheel (Winkler).
  # Damping is not bought separately: a softer pad (or a ballast layer softened by under-sleeper pads)
  # keeps its material's loss factor, so each damping scales with its stiffness ("scales"). The lumped
  # rail and sleeper masses follow the designed stiffness as the lumping does (the rail that moves with a
  # wheel grows as the support softens, as K_t^(-1/3)); the report lists them.
  variables:
    # studded rubber to stiff HDPE pads (lumped values; the report gives them per rail seat); stiffer pads pass
    # the impact (P1) and high-frequency wheel loads to the sleepers, which this lumped track does not resolve
    k_pad: {min: 150 MN/m, max: 2 GN/m, scales: c_pad}
    k_ballast: {min: 120 MN/m, max: 600 MN/m, scales: c_ballast}    # ballast with or without USPs
  objective:
    - {type: rms, output: {force: ballast_1}, speed: nominal, band: [4 Hz, 80 Hz]}
  constraints:
    - {type: static_deflection, body: rail_1, max: 1.2 mm}
    - {type: wheel_load_ratio, inputs: [wheel_1], max: 0.2, speed: max}
    - {type: stability}
    - {type: max_ratio, term: {type: wb_rms, output: {acceleration: car, x: 0 m}, speed: nominal}, max: 1.02}
  frequencies: {min: 0.3 Hz, max: 200 Hz, points: 256}   # the input band ends at 178 Hz at 320 km/h
  optimizer: {method: lbfgs, starts: 2, seed: 0}
