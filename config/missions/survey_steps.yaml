# A stepped profile: down in 5 m stages with short holds (e.g. a water-column sampling cast), then up.
- depth: 5
  hold: 10
- depth: 10
  hold: 10
- depth: 15
  hold: 10
  tolerance: 0.05
- depth: 8
  hold: 5
- surface: true
