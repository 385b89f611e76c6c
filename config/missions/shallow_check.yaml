# A quick shallow checkout dive after deployment: 2 m, hold, surface.
- depth: 2.0
  hold: 15
  tolerance: 0.05
- surface: true
  hold: 2
