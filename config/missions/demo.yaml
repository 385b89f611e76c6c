# The `make run` demo: two depths with a hold at each, then back to the surface.
# Depth in m (positive down), hold in s of vehicle time, tolerance in m (how close counts as arrived).
- depth: 5.0
  hold: 5
- depth: 12.0
  hold: 5
  tolerance: 0.1
- surface: true
