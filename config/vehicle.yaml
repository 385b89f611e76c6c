# uvsitl defaults, one file per area; every *.yaml here is merged (each section in one file only).
# SI units throughout; z is depth, positive down. Override with --config FILE (any subset of the
# sections of all these files) and --set section.key=value.

vehicle:            # Table 1 of the paper: estimates and uncertainty bounds, A z'' + C z'|z'| + N = U + D
  A: 89.0           # kg, mass plus added mass (A^)
  C: 52.0           # kg/m, quadratic heave drag (C^)
  N: 6.0            # N, net buoyancy B - W (> 0 floats up with thrust off)
  dA: 17.8          # kg, bound on |A - A^| the controller is designed for
  dC: 10.4          # kg/m, bound on |C - C^|
  dN: 0.0           # N, bound on |N - N^|
  d: 5.0            # N, bound on the disturbance |D|

thrust:             # Table 2 and the thrust bounds; positive pushes down
  U1: 0.0           # N, braking thrust of a descent (thrust off: coast)
  U2: 46.0          # N, cruise thrust of a descent (the designed "most efficient" thrust)
  min: -79.8        # N, lower thrust bound (paper: -100), within what energy.thrusters give in reverse (79.8 N)
  max: 100.0        # N, upper thrust bound, within what they give forward (2 T200 at 16 V: 103.0 N)

energy:             # electrical power of the thrusters plus a hotel load
  curve: t200_16v   # t200_12v | t200_16v (BlueRobotics T200 table) | power_law
  thrusters: 2      # vertical thrusters sharing the thrust equally
  power_law_k: 0.12 # kgf per W^exponent for curve: power_law, T = k P^exponent
  power_law_exponent: 0.64
  hotel_w: 15.0     # W, electronics and sensors, drawn all the time
  battery_wh: 200.0 # Wh, battery capacity for the remaining-charge figure

payload:            # a load carried and released by a mission's MAV_CMD_DO_GRIPPER (param2 0) in AUTO
  weight: 0.0       # N, its weight in water (0: none); vehicle.N is the net buoyancy with it on board

uncertainty:        # plant-only variations, Eqs. 48-51; the controller never sees them
  a: 0.0            # -, A = A^ (1 + a sin(2|z'| t)), C = C^ (1 + a sin(2|z'| t))
  disturbance: 0.0  # N, D = disturbance * sin(disturbance_omega t + disturbance_phase)
  disturbance_omega: 2.0   # rad/s
  disturbance_phase: 3.141592653589793  # rad

thrusters:          # the SITL's vertical T200s as the plant's truth (uvsitl.world.propulsion); simulate and Monte Carlo stay ideal
  ideal: false      # true: the commanded thrust exactly, clipped to what the thrusters give (no ESC, no spin-up)
  dead_band_us: 25.0  # us, ESC dead band either side of 1500 us (Blue Robotics Basic ESC: +-25 us)
  spin_up_s: 0.1    # s, first-order time constant of a thruster reaching a new thrust (0: at once)

battery:            # the pack the thrusters draw from, plant truth (the firmware's estimate is energy.battery_wh)
  cells: 4          # Li-ion cells in series (4S: 16.8 V full, 12 V empty)
  capacity_ah: 18.0 # Ah (Blue Robotics 4S 18 Ah)
  internal_resistance_ohm: 0.04  # ohm, the pack's; the voltage sags by I R under load, and the thrust with it
  charge: 1.0       # -, state of charge at the start (0..1)
