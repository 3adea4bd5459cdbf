# Bilayer cantilever bending (Section 7.3, Figs 9-11), published-script options:
# μ0 = 1.56 MPa, μ_a = μ0/16, a0 = 0.08, no k1/k2 term, 80x8 triangles, 6 kV.
case: bending
preset: published
title: Bilayer cantilever bending, published-script options
material:
  r: 1.5
  theta0: 5.0
geometry:
  aspect_ratio: 10
  electrode_height: 0.5
  nx: 80
  ny: 8
  cell: triangle
loading:
  rate: 1.0
  phi_max: 6000.0
  steps: 200
