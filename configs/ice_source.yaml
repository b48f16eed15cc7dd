# ICE3 / Velaro E (AVE S-103) intermediate coach in the pitch plane as its source describes it (10 DOF:
# car body bounce and pitch, two bogies in bounce and pitch, four wheelsets on a linearised wheel-rail
# contact stiffness; linear springs and viscous dampers, a rigid car body). The shipped main job,
# configs/ice.yaml, is the same coach as a suspension team releases it (air springs, damper end bushes,
# the flexible body); this one is the reference the studies, benchmarks and physics tests use, and a
# quick design problem (about 30 s).
# Source: Goicolea 2014, "Simplified mechanical description of AVE S-103 - ICE3 Velaro E high speed
# train" (UPM), as transcribed in TTB-2D.
# Convention: the source gives suspension values per side (per axle box, per air spring). This plane
# model has one element per wheelset / per bogie standing for both sides, so stiffness and damping
# are doubled (2 x per-side value); masses and inertias are not doubled.
name: ICE3 / Velaro E intermediate coach, source model (pitch plane, 10 DOF)
vehicle:
  template: pitch_plane
  options: {track: elastic}
  convention: plane model, suspension values = 2 x per-side values
  parameters:
    m_c: 47800 kg
    I_c: 1957888 kg*m^2
    m_b: 3500 kg
    I_b: 1715 kg*m^2
    m_w: 1800 kg
    l_c: 8.6875 m          # half bogie spacing
    l_b: 1.25 m            # half wheelbase
    k_p: 2.4 MN/m          # 2 x 1.2 MN/m per axle box
    c_p: 20 kN*s/m         # 2 x 10 kN*s/m per axle box
    k_s: 0.7 MN/m          # 2 x 0.35 MN/m per air spring
    c_s: 40 kN*s/m         # 2 x 20 kN*s/m per air spring
    k_H: 2.0 GN/m          # linearised Hertzian contact, 2 x 1.0 GN/m per wheel
scenario:
  # ICE3 in Germany runs at 300-320 km/h; the band covers the high-speed running range.
  speed: {nominal: 300 km/h, min: 200 km/h, max: 320 km/h}
  excitations:
    # slab-track units (about 6.5 m), rail welds / short-wave periodic defects and bridge spans
    - {name: slab-track units, wavelength: 6.5 m, harmonics: [1, 2]}
    # bridge deflection under a passing car is close to a half sine: its first harmonic dominates
    - {name: bridge spans, wavelength: 25 m, harmonics: [1]}
  # German low-disturbance vertical spectrum, stated for 0.5-80 m wavelengths. At 300 km/h 80 m is 1.04 Hz,
  # above the car-body modes (0.75-1.1 Hz), so the range is extended explicitly to 150 m (EN 13848 D3
  # wavelengths, 70-150 m): 0.56 Hz at 300 km/h. Reports state the band and the extrapolation.
  track_spectrum: {name: german_low, wavelength_max: 150 m}
design:
  # Tune the primary and secondary suspension for ride comfort (Wb at the car centre and over the front
  # bogie, x = +l_c; 300 km/h, worst of tare and laden) under the limits a design review applies:
  # * car-body bounce and pitch oscillate at 0.7-1.2 Hz in every load case (damped frequency): below
  #   ~0.7 Hz a coach body moves into the kinetosis range (ISO 2631-1 Annex D: 0.1-0.5 Hz);
  # * car-body modes 10 % clear of every excited band; bogie modes (ζ ≈ 0.3, damped) 10 % clear of the
  #   bridge-span band (2.2-3.6 Hz) only: the baseline bogie pitch (10.5 Hz) sits in the slab-unit band
  #   (8.5-13.7 Hz), and leaving it needs a primary ~3 x softer than a high-speed bogie carries; a
  #   damped mode there is judged by its forced response: the steady-state
  #   bogie acceleration over the wheelset on a row of slab-unit joints (200-320 km/h) may not rise
  #   more than 10 % (the ratio does not depend on the joints' depth: the model is linear; 21 speeds
  #   resolve the resonance of a mode with zeta ~ 0.3);
  # * primary static deflection <= 65 mm (a high-speed primary is 50-60 mm: coupler height, wheel wear);
  # * secondary travel envelope: 3 sigma at 300 km/h within a 30 mm clearance to the bump stop (the
  #   fixed k_s stands for levelled air springs, whose tare-laden sag does not use it; configs/ice.yaml
  #   models them);
  # * no mode below 20 Hz less than 10 % damped; stable;
  # * the body transmissibility peak and the Wf (motion sickness) weighted acceleration no more than
  #   10 % above the baseline in any load case: Wb must not be bought with low-frequency body motion.
  variables:
    k_p: {min: 0.6 MN/m, max: 6 MN/m}      # all four primary springs as one (plane values)
    c_p: {min: 4 kN*s/m, max: 80 kN*s/m}
    k_s: {min: 0.3 MN/m, max: 1.6 MN/m}    # both secondary air springs as one
    c_s: {min: 8 kN*s/m, max: 160 kN*s/m}
  objective:
    - {type: wb_rms, output: {acceleration: car, x: 0 m}, speed: nominal}
    - {type: wb_rms, output: {acceleration: car, x: l_c}, speed: nominal}
  load_case_objective: max
  constraints:
    - {type: frequency_window, mode: [car body bounce, car body pitch], min: 0.7 Hz, max: 1.2 Hz}
    - {type: resonance_avoidance, modes: [car body bounce, car body pitch], margin: 0.1}
    - {type: resonance_avoidance, modes: [front bogie bounce, front bogie pitch, rear bogie bounce, rear bogie pitch],
       margin: 0.1, excitations: [bridge spans]}
    - {type: static_deflection, element: primary_1, max: 65 mm}
    - {type: travel_envelope, element: secondary_1, clearance: 30 mm, k: 3, levelled: true, speed: nominal}
    - {type: min_damping_ratio, min: 0.1, max_frequency: 20 Hz}
    - {type: stability}
    - {type: max_ratio, term: {type: peak_transmissibility, output: {displacement: car}, speed: nominal}, max: 1.1}
    - {type: max_ratio, term: {type: wf_rms, output: {acceleration: car, x: 0 m}, speed: nominal}, max: 1.1}
    - type: max_ratio
      term: {type: periodic_response, output: {acceleration: bogie_1, x: l_b}, speed: band, speed_points: 21,
             feature: {excitation: slab-track units, depth: 0.5 mm, length: 1 m}}
      max: 1.1
      load_cases: [tare]   # the bogie's response does not depend on the body's payload (to 4 digits)
  load_cases:
    # 47.8 t is the intermediate coach in service; laden adds about 6.4 t of passengers (80 x 80 kg),
    # with the pitch inertia scaled by the same factor (payload spread like the body mass).
    - {name: tare, parameters: {m_c: 47.8 t, I_c: 1957888 kg*m^2}}
    - {name: laden, parameters: {m_c: 54.2 t, I_c: 2220033 kg*m^2}}
  frequencies: {min: 0.3 Hz, max: 80 Hz, points: 256}
  optimizer: {method: lbfgs, starts: 8, seed: 0}
