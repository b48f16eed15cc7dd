# ICE3 / Velaro E (AVE S-103) intermediate coach in the pitch plane (10 DOF: car body bounce and
# pitch, two bogies in bounce and pitch, four wheelsets on a linearised wheel-rail contact stiffness).
# Source: Goicolea 2014, "Simplified mechanical description of AVE S-103 - ICE3 Velaro E high speed
# train" (UPM), as transcribed in TTB-2D; see ../shared/REFERENCES.md §5.
# Convention: the source gives suspension values per side (per axle box, per air spring). This plane
# model has one element per wheelset / per bogie standing for both sides, so stiffness and damping
# are doubled (2 x per-side value); masses and inertias are not doubled.
name: ICE3 / Velaro E intermediate coach (pitch plane)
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
    - {name: bridge spans, wavelength: 25 m, harmonics: [1, 2, 3]}
  track_spectrum: german_low
