# The seed paper's §6 wagon: car body on one bogie (2-DOF bogie–car model, seed eqs 15–16).
# Quantities are the paper's; the track displacement Y enters the bogie through K_b and D_b.
name: Seed paper wagon (2-DOF bogie-car, §6)
vehicle:
  template: bogie_car_2dof
  parameters:
    M_w: 40 t            # car body
    M_b: 10 t            # bogie
    K_w: 1500 kN/m       # secondary: car body - bogie
    K_b: 2500 kN/m       # primary: bogie - track
    D_w: 50 kN*s/m
    D_b: 10 kN*s/m
scenario:
  # Jointed track at 20 m: the car-body mode (4.75 rad/s; the paper prints 4.66) is excited at
  # 54.5 km/h (seed eq. 17; the paper gives 53.5 km/h), see studies/paper_wagon.md.
  # The wagon runs between 40 and 120 km/h (nominal 120 km/h), so that resonance lies in its band.
  speed: {nominal: 120 km/h, min: 40 km/h, max: 120 km/h}
  excitations:
    - {name: rail joints, wavelength: 20 m, harmonics: [1, 2, 3]}
  track_spectrum: fra4
