# Euler buckling of a clamped-clamped strip (no field): the check of the
# stability analysis. L/h = 20; critical end shortening π²/3 (h/L)² = 0.822 %
# for a thin strip, a few per cent lower with shear deformation.
case: compression
preset: published
title: Clamped-clamped strip under end shortening, L/h = 20
geometry:
  aspect_ratio: 20
  nx: 80
  ny: 4
loading:
  shortening: 0.012
  steps: 24
