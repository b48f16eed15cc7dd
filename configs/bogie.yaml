# Two-axle bogie in lateral and yaw: frame and two wheelsets on primary springs per axle box, the frame
# on the secondary suspension to the car body (taken as fixed) with yaw dampers; linear creep.
# Illustrative values of a passenger bogie (not a published vehicle). Gravitational stiffness and spin
# creep are left out. Critical speed 464 km/h with the yaw dampers, 313 km/h without (studies/hunting.md).
name: Two-axle bogie, lateral and yaw (hunting)
vehicle:
  template: bogie_lateral
  options: {secondary: ground, yaw_dampers: "yes"}
  convention: 3-D values per axle box (primary) and per side (secondary, yaw dampers)
  parameters:
    m_f: 2.6 t              # bogie frame
    I_f: 1500 kg*m^2        # frame yaw inertia
    m_w: 1.5 t
    I_w: 700 kg*m^2
    a: 1.25 m               # half wheelbase
    b1: 1.0 m               # lateral half spacing of the primary springs
    k_px: 10 MN/m           # primary longitudinal per axle box
    k_py: 5 MN/m            # primary lateral per axle box
    k_sy: 0.3 MN/m          # secondary lateral (whole bogie)
    c_sy: 20 kN*s/m
    k_sx: 0.15 MN/m         # secondary longitudinal per side
    b2: 1.2 m               # half spacing of the secondary springs and yaw dampers
    c_yd: 200 kN*s/m        # yaw damper per side
    f11: 10 MN
    f22: 10 MN
    conicity: 0.15
    r0: 0.45 m
    b: 0.75 m
scenario:
  speed: {nominal: 250 km/h, min: 120 km/h, max: 300 km/h}
design:
  # Curving wants a soft primary yaw stiffness (k_px) and a small yaw damper; stability wants them
  # large. Minimise both (normalised by their baseline values) subject to a hunting speed at least 10 %
  # above the top speed over the conicity range the wheels see in service (0.05 new profiles to 0.3
  # worn), and no hunting below the top speed with one of the two yaw dampers failed (a plane model
  # halves the yaw damping: factors act on whatever damping the design gives). A design checked at the
  # nominal conicity alone drove the yaw damper to its bound with V* = 1.1 V_max at 0.15 only (the
  # domain review): worn wheels would hunt at 318 km/h on the baseline already.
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
  load_cases:
    - {name: new wheels, parameters: {conicity: 0.05}}
    - {name: nominal, parameters: {conicity: 0.15}}
    - {name: worn wheels, parameters: {conicity: 0.3}}
    - {name: one yaw damper failed, parameters: {conicity: 0.15}, factors: {c_yd: 0.5}}
  optimizer: {method: lbfgs, starts: 4, seed: 0}
