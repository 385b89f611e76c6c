# uvsitl defaults, one file per area; every *.yaml here is merged (each section in one file only).
# SI units throughout; z is depth, positive down. Override with --config FILE (any subset of the
# sections of all these files) and --set section.key=value.

controller:         # Table 2: sliding-mode controller, Eqs. 38-47
  lambda: 5.0       # 1/s, sliding surface slope
  phi: 0.1          # m/s, boundary layer thickness of sat(s/phi)
  eta: 0.001        # m/s^2, sliding condition margin
  xi: 0.996         # -, the acceleration segment ends at xi * v_m (Eq. 26)
  switch: sat       # sat | sign, Eq. 47 or Eq. 45
  integral: false   # true: integral surface s = e' + 2 lambda e + lambda^2 int(e) (Slotine & Li), no steady
                    # depth offset under a steady force; false: the paper's Eq. 38
  kind: smc         # smc (the paper's EET tracked by the SMC) | ardusub (ArduSub's AC_PosControl depth axis, its own
                    # trajectory shaping, the psc section's gains): what simulate and compare fly

psc:                # ArduSub's depth controller (controller.kind ardusub) at the firmware's defaults (ArduSub 4.7.0-dev
                    # reports these); ArduPilot's autotest sub.parm, which its SITL loads, sets accz_p 2, accz_i 4,
                    # accz_ff 0.75, jerk_z 8. Gains in ArduPilot's units, speeds and accelerations in SI
  posz_p: 3.0       # 1/s, PSC_POSZ_P: the position sqrt controller's gain
  jerk_z: 50.0      # m/s^3, PSC_JERK_Z: the shaping's jerk (also bounded by the acceleration PID's filters)
  thst_hover: 0.5   # 0..1, MOT_THST_HOVER: the throttle around which the acceleration PID works (never learned)
  throttle_cutoff_hz: 2.0  # Hz, the motors' throttle filter the position controller asks for
  velz_p: 8.0       # 1/s, PSC_VELZ_P
  velz_i: 0.0       # 1/s^2, PSC_VELZ_I
  velz_d: 0.0       # -, PSC_VELZ_D
  velz_ff: 0.0      # -, PSC_VELZ_FF
  velz_imax: 10.0   # m/s^2, PSC_VELZ_IMAX (1000 cm/s^2)
  velz_fltt_hz: 0.0 # Hz, 0: no filter
  velz_flte_hz: 5.0 # Hz, PSC_VELZ_FLTE
  velz_fltd_hz: 5.0 # Hz, PSC_VELZ_FLTD
  accz_p: 0.5       # per-mille throttle per cm/s^2, PSC_ACCZ_P
  accz_i: 0.1       # per-mille per cm/s, PSC_ACCZ_I
  accz_d: 0.0       # PSC_ACCZ_D
  accz_ff: 0.0      # PSC_ACCZ_FF
  accz_imax: 100.0  # per-mille, PSC_ACCZ_IMAX (raised to the hover throttle's 500 in flight)
  accz_fltt_hz: 0.0 # Hz, PSC_ACCZ_FLTT
  accz_flte_hz: 20.0  # Hz, PSC_ACCZ_FLTE
  accz_fltd_hz: 0.0 # Hz, PSC_ACCZ_FLTD
  speed_down: 1.5   # m/s, WPNAV_SPEED_DN: GUIDED's shaping and correction limits
  speed_up: 2.5     # m/s, WPNAV_SPEED_UP
  accel: 1.0        # m/s^2, WPNAV_ACCEL_Z
  sensing: truth    # the depth the controller sees: truth, the plant's (as the SMC does: the comparisons' default);
                    # sitl, ArduSub's in ArduPilot's SITL (its barometer's noise and centimetres, its re-zeroing at
                    # the surface, its estimate: firmware_sim.estimation.ardusub_depth), as the real one flies
                    # `uvsitl physics`
  baro_noise_m: 0.02     # m, SIM_BARO_RND (ArduPilot's sub.parm): the SITL barometer's uniform noise bound
  baro_spec_grav: 1.024  # BARO_SPEC_GRAV (config/ardupilot/uvsitl-json.parm): ArduSub's 9800 Pa/m times this
  estimate_tc_s: 2.0     # s, the estimate's time constant (AP_InertialNav's filter standing for EKF3) and how much
  height_delay_s: 0.045  # s earlier than read it takes a reading (EKF3 stamps it EK3_HGT_DELAY + 6 ms early, the
                         # SITL's barometer has no delay): fitted to the real ArduSub's logged EKF3 along the dive
                         # and in the hold (firmware_sim.estimation.ardusub_depth)

planner:
  kind: eet         # eet | eet-boost (a descent boosts at boost_thrust first, then the EET) |
                    # time-optimal (Loc et al. 2014: full thrust, then full reverse)
  continuous: false # true: cruise at xi * v_m, removing the paper's (1 - xi) v_m velocity step at t1
  max_depth: 100.0  # m, deepest goal accepted
  boost_thrust: 19.61  # N, eet-boost only: the thrust U3 (> thrust.U2) a descent starts with (2 T200s at 1 kgf)
  boost_fraction: 0.63 # eet-boost only, in [0, 1]: the boost ends this far from the start speed to the speed from
                       # which coasting would stop at the target, at most xi * v_m (0: the plain EET). Both from
                       # `uvsitl design --target 2` at its energy-optimal U2

simulate:
  dt: 0.001         # s, fixed RK4 step of the offline simulation (controller runs every step)
  settle_time: 5.0  # s, simulated after the planned arrival
  arrival_tolerance: 0.02  # m, arrival = first time after which |z - target| stays below this
