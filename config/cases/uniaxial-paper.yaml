# Uniaxial tension validation (Section 7.1, Fig 5): plane stress, Tables 1-2
# (r = 5.5, six branches), Kelvin-Voigt damping, θ0 = 45°, 0.01 1/s to λ = 2.5.
case: uniaxial
preset: paper
title: Uniaxial tension, θ0 = 45°, 0.01 1/s
material:
  theta0: 45.0
loading:
  strain_rate: 0.01
  stretch_max: 2.5
  steps: 150
