# uvsitl defaults, one file per area; every *.yaml here is merged (each section in one file only).
# SI units throughout; z is depth, positive down. Override with --config FILE (any subset of the
# sections of all these files) and --set section.key=value.

sitl:               # `uvsitl run`: the fixed-rate loop and its MAVLink endpoints
  physics_hz: 1000  # Hz, plant integration rate (fixed-step RK4)
  autopilot_hz: 400 # Hz, firmware loop rate (ArduSub's main loop)
  speedup: 1.0      # simulated seconds per wall second (--speedup overrides; --speedup max runs flat out)
  miss_tolerance_s: 0.001  # s (wall), lateness of a tick beyond which it counts as a deadline miss
  max_lag_s: 1.0    # s (wall), lag after which the loop stops catching up (re-anchors) and reports the shortfall
  report_interval_s: 5.0   # s (wall), window over which the achieved speedup is checked and reported
  max_peers: 16     # ground stations answered at once; the longest-silent is forgotten first
  peer_timeout_s: 30.0  # s (wall), a ground station silent this long stops getting streams (it sends heartbeats)
  params_save_interval_s: 0.5  # s (wall), how often changed parameters and mission are written to --params-file
  plain_python_max_speedup: 2.0  # paced at or below this speedup the kernels run as plain Python (no compiler to load); 0: always compiled

sensors:            # what the firmware sees: the Bar30 depth sensor (ArduSub's SCALED_PRESSURE2) and the IMU
  ideal: false              # true: the exact pressure and the true velocity each tick (no noise, no IMU)
  water_density: 1000.0     # kg/m^3, fresh water (ArduSub's BARO_SPEC_GRAV 1.0); sea water ~1025
  gravity: 9.80665          # m/s^2
  atmosphere_pa: 101325.0   # Pa, pressure at the surface
  pressure_noise_pa: 57.0   # Pa, RMS sample noise at ArduPilot's OSR 1024, estimated: 0.2 mbar (OSR 8192) * sqrt(8)
  pressure_step_pa: 10.0    # Pa, the reading's resolution (the MS5837-30BA reports 0.1 mbar)
  accel_noise_density: 0.00098  # m/s^2/sqrt(Hz), accelerometer white noise (ICM-20602: 100 ug/sqrt(Hz))
  accel_bias_mps2: 0.0      # m/s^2, the accelerometer's bias (+ down) ...
  accel_bias_std_mps2: 0.02 # m/s^2, ... plus one drawn from the seed with this standard deviation
  temperature_c: 15.0       # degC, water temperature
  enclosure_warming_c: 8.0  # degC the electronics warm the sealed enclosure above the water (its board barometer,
                            # SCALED_PRESSURE: FS_PRESS_MAX and FS_TEMP_MAX watch it); its pressure follows (p0 T/T0)
  enclosure_warming_s: 600.0  # s, time constant of that warming
  seed: 0                   # noise generator seed, for reproducible runs
