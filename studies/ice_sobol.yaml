# Sobol design of experiments over the ICE3 coach's suspension (primary and secondary, plane values):
# modes, damping, ride comfort and the design section's constraint margins for 1024 designs.
# Run: python -m trackopt.study studies/ice_sobol.yaml --out out/ice_sobol
# Sensitivities at the config's values: python -m trackopt.study studies/ice_sobol.yaml --sensitivity
study:
  name: ICE3 coach suspension, Sobol DOE
  config: ../configs/ice_source.yaml
  design:
    type: sobol
    n: 1024
    seed: 0
    parameters:
      k_p: {min: 0.6 MN/m, max: 6 MN/m}
      c_p: {min: 4 kN*s/m, max: 80 kN*s/m}
      k_s: {min: 0.3 MN/m, max: 1.6 MN/m}
      c_s: {min: 8 kN*s/m, max: 160 kN*s/m}
  outputs: [frequencies, damping_ratios, peak_transmissibility, rms, sperling, wb, resonance_speeds,
            constraint_margins]
  chunk_size: 128
  format: both
