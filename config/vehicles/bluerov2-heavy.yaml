# BlueROV2 Heavy (von Benzon et al. 2022 heave identification), four vertical T200s at 16 V
#
# Source: M. von Benzon, F. F. Sorensen, E. Uth, J. Jouffroy, J. Liniger, S. Pedersen, "An open-source
# benchmark simulator: control of a BlueROV2 underwater robot", J. Mar. Sci. Eng. 10(12) 1898, 2022,
# heave row of its parameter table (after Wu 2018, "6-DoF modelling and control of a remotely operated
# vehicle", Flinders University): m = 13.5 kg, displaced volume V = 0.0134 m^3, added mass Z_w' = 18.68 kg,
# linear drag Z_w = 33.0 N s/m, quadratic drag Z_w|w| = 190 N s^2/m^2.
#
# A = m + Z_w' = 32.18 kg.
# C: the plant is quadratic only, so the linear term is folded in at the cruise speed v_c = 0.5 m/s
#   (ArduSub's PILOT_SPEED_UP/DN default 50 cm/s): C = Z_w|w| + Z_w / v_c = 190 + 66 = 256 kg/m, exact at
#   v_c. Over 0.25..1 m/s the true C_eff(v) = 190 + 33/v spans 223..322 kg/m, so dC = 66 kg/m; below
#   0.25 m/s the fold's residual force 33 v - 132 v^2 is at most 2.1 N, inside d.
# N = rho g V - m g = 131.41 - 132.39 = -0.98 N in fresh water (rho 1000, g 9.80665): it sinks slowly.
#   dN = 3.3 N: the change of buoyancy from fresh to sea water, (1025 - 1000) g V = 3.29 N.
# dA = 0.2 A = 6.44 kg: Table 1's relative bound on A (17.8 / 89).
# d = 22 N: the thrust the four T200s lose at the empty battery (4 x 3.3 V = 13.2 V: 21 % of their 16 V
#   thrust) at the peak SMC thrust, 0.21 x 104.8 = 21.7 N, which `uvsitl design` checks d against (the
#   fold's 2.1 N comes below 0.25 m/s, far from that peak); Table 1's 5 N would leave it uncovered.
# Thrusts: 4 T200 at 16 V give -159.65 .. 205.94 N (firmware_sim.control.thrusters), so min/max -159.6/205.9 N.
#   U2 = N + C v_c^2 = 63.0 N cruises at v_c; U1 = -10 N brakes at every corner of the uncertainty box
#   (it must be below N - dN = -4.28 N). Checked with:
#   uvsitl design --target 10 --vehicle bluerov2-heavy
#   -> SMC thrust along the plan -65.74 .. 104.83 N, within the thrust bounds; every bound ok against
#      the plant (d 22 N vs 21.72 N); arrival 20.73 s (worst 23.68 s). Its energy-optimal U2 is 9.53 N
#      at 0.203 m/s: 2.5 times slower, 3.8 times less J/m.

vehicle:
  A: 32.18
  C: 256.0
  N: -0.98
  dA: 6.44
  dC: 66.0
  dN: 3.3
  d: 22.0

thrust:
  U1: -10.0
  U2: 63.0
  min: -159.6
  max: 205.9

energy:
  curve: t200_16v
  thrusters: 4

position:           # under water a BlueROV2 has no GPS (no USBL fitted): its depth alone is known, so GUIDED, AUTO,
  gps: false        # CIRCLE and POSHOLD are refused ("Mode change failed: GUIDED requires position"), as ArduSub
                    # refuses them; ALT_HOLD takes a ground station's depth goal (SET_POSITION_TARGET_GLOBAL_INT)
