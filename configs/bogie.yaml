# Two-axle bogie in lateral and yaw under its share of a car body: frame and two wheelsets on primary
# springs per axle box, the frame on the secondary suspension to the car body (lateral DOF, half a 40 t
# body) with yaw dampers on their end bushes; linear creep. Illustrative values of a passenger bogie (not a
# published vehicle). Gravitational stiffness, spin creep and the car body's yaw and roll are left out:
# the critical speeds are linear (equivalent conicity); EN 14363 judges stability on the non-linear
# vehicle, whose limit cycles can start below the linear V*.
name: Two-axle bogie, lateral and yaw (hunting)
vehicle:
  template: bogie_lateral
  # The yaw damper acts through its end bushes and oil column: a series stiffness k_yd that turns part
  # of its damping into stiffness at the 4-8 Hz hunting frequency (a rigidly mounted damper overstates
  # the stability it buys). The car body is free on the secondary, so car-body hunting at low conicity
  # (a ~1 Hz body mode) shows where it occurs.
  options: {secondary: car, yaw_dampers: series}
  convention: 3-D values per axle box (primary) and per side (secondary, yaw dampers)
  parameters:
    m_f: 2.6 t              # bogie frame
    I_f: 1500 kg*m^2        # frame yaw inertia
    m_w: 1.5 t
    I_w: 700 kg*m^2
    m_c: 20 t               # the car body's share over this bogie (half a 40 t body)
    a: 1.25 m               # half wheelbase
    b1: 1.0 m               # lateral half spacing of the primary springs
    k_px: 10 MN/m           # primary longitudinal per axle box
    k_py: 5 MN/m            # primary lateral per axle box
    k_sy: 0.3 MN/m          # secondary lateral (whole bogie)
    c_sy: 20 kN*s/m
    k_sx: 0.15 MN/m         # secondary longitudinal per side
    b2: 1.2 m               # half spacing of the secondary springs and yaw dampers
    c_yd: 200 kN*s/m        # yaw damper per side
    k_yd: 10 MN/m           # yaw damper end bushes and oil column per side (typical 5-20 MN/m)
    f11: 10 MN
    f22: 10 MN
    conicity: 0.15
    r0: 0.45 m
    b: 0.75 m
scenario:
  speed: {nominal: 250 km/h, min: 120 km/h, max: 300 km/h}
design:
  # Curving wants a soft primary yaw stiffness (k_px) and a small yaw damper; stability wants them
  # large. Minimise both (normalised by their baseline values) subject to
  # * a hunting speed at least 10 % above the top speed (330 km/h) over the conicity range the wheels
  #   see in service (0.05 new profiles to 0.3 worn);
  # * no hunting below the top speed with one yaw damper failed: the two sides stand for one damper each,
  #   so halving c_yd and k_yd on both gives the yaw impedance of the one damper left on its bushes;
  # * a damping margin at the operating speed: no mode below 20 Hz less than 5 % damped at 250 km/h on
  #   worn wheels (a bogie 10 % below its critical speed can be lightly damped and ride badly);
  # * all of it with the end bushes at 5, 10 (the config's) and 20 MN/m: their stiffness scatters and
  #   ages, and the soft end removes most of the yaw damping at the hunting frequency.
  variables:
    k_px: {min: 1 MN/m, max: 40 MN/m}
    c_yd: {min: 10 kN*s/m, max: 600 kN*s/m}
  objective:
    - {type: parameter, parameter: k_px}
    - {type: parameter, parameter: c_yd, weight: 0.5}
  constraints:
    - {type: critical_speed, margin: 0.1, bracket: [5 km/h, 1200 km/h],
       load_cases: [new wheels, nominal, worn wheels]}
    - {type: critical_speed, margin: 0.0, bracket: [5 km/h, 1200 km/h], load_cases: [one yaw damper failed]}
    - {type: min_damping_ratio, min: 0.05, max_frequency: 20 Hz, speed: nominal, load_cases: [worn wheels]}
  load_cases:
    - {name: new wheels, parameters: {conicity: 0.05}}
    - {name: nominal, parameters: {conicity: 0.15}}
    - {name: worn wheels, parameters: {conicity: 0.3}}
    - {name: one yaw damper failed, parameters: {conicity: 0.15}, factors: {c_yd: 0.5, k_yd: 0.5}}
  variants:
    - {name: soft bushes, parameters: {k_yd: 5 MN/m}}
    - {name: stiff bushes, parameters: {k_yd: 20 MN/m}}
  optimizer: {method: lbfgs, starts: 4, seed: 0}
