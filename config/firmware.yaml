# uvsitl defaults, one file per area; every *.yaml here is merged (each section in one file only).
# The firmware's parameter defaults beyond the vehicle and controller: failsafes (ArduSub's names and
# values in the comments), telemetry stream rates (SR0_*) and the autopilot's own settings.

failsafe:
  gcs_enable: 2         # FS_GCS_ENABLE on GCS heartbeat loss: 0 off, 1 warn, 2 disarm, 3 depth hold, 4 surface
  gcs_timeout: 5.0      # s, FS_GCS_TIMEOUT
  gcs_sysid: 255        # SYSID_MYGCS, the ground station whose heartbeat counts
  pilot_input: 2        # FS_PILOT_INPUT on MANUAL_CONTROL loss: 0 off, 1 warn (neutral sticks), 2 disarm
  pilot_timeout: 3.0    # s, FS_PILOT_TIMEOUT
  leak_enable: 1        # FS_LEAK_ENABLE: 0 off, 1 warn, 2 surface (the leak detector is simulated by SIM_LEAK)
  batt_low_mah: 0.0     # mAh, BATT_LOW_MAH: remaining charge that is low (0: off)
  batt_low_act: 0       # BATT_FS_LOW_ACT: 0 none, 1 warn, 2 disarm, 3 surface
  batt_crt_mah: 0.0     # mAh, BATT_CRT_MAH: remaining charge that is critical (0: off)
  batt_crt_act: 0       # BATT_FS_CRT_ACT: as batt_low_act

streams:                # Hz, ArduSub's default SR0_* rates; REQUEST_DATA_STREAM and SET_MESSAGE_INTERVAL change them
  raw_sens: 2.0         # RAW_IMU, SCALED_IMU2, SCALED_PRESSURE (the enclosure), SCALED_PRESSURE2 (the Bar30)
  ext_stat: 2.0         # SYS_STATUS, MISSION_CURRENT, GPS_RAW_INT, NAV_CONTROLLER_OUTPUT, POSITION_TARGET_GLOBAL_INT,
                        # NAMED_VALUE_FLOAT
  rc_chan: 2.0          # SERVO_OUTPUT_RAW, RC_CHANNELS
  raw_ctrl: 0.0
  position: 3.0         # GLOBAL_POSITION_INT, LOCAL_POSITION_NED, POSITION_TARGET_LOCAL_NED
  extra1: 10.0          # ATTITUDE, AHRS2
  extra2: 10.0          # VFR_HUD
  extra3: 3.0           # SYSTEM_TIME, BATTERY_STATUS, RANGEFINDER, DISTANCE_SENSOR, EKF_STATUS_REPORT
  params: 0.0
  adsb: 0.0

autopilot:
  battery_cells: 4              # Li-ion cells in series (voltage 4.2 V/cell full, 3.3 V/cell empty)
  arrival_tolerance: 0.1        # m, within this of the goal after the planned arrival time counts as arrived
  surface_depth: 0.1            # m, shallower is at the surface (ArduSub SURFACE_DEPTH -10 cm)
  motor_dead_band_us: 25.0      # us, the ESCs' dead band either side of 1500 us that the motor output steps over, so
                                # a small thrust command is not lost in it (0: ArduSub's plain linear 1500 +- 400 us)
  # the alpha-beta filter runs only on readings without an accelerometer (e.g. SIM_BARO_RND on the ideal sensor)
  velocity_filter_alpha: 0.05   # -, its position gain per autopilot tick
  accel_filter_tau: 0.05        # s, low-pass of the acceleration estimate (telemetry)
  inertial_nav_tc: 1.0          # s, time constant of the accelerometer + pressure fusion (AP_InertialNav's TC_Z)
