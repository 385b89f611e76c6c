# uvsitl defaults, one file per area; every *.yaml here is merged (each section in one file only).
# The vehicle stays where it starts (the plant is the depth axis); docs/sitl.md, Position and home.

position:           # where the vehicle is, and whether it knows it (ArduSub's GPS)
  gps: true         # a horizontal position from boot: ArduPilot SITL's GPS, or under water a USBL (e.g. a Water
                    # Linked UGPS) feeding ArduSub's GPS input; GUIDED, AUTO, CIRCLE and POSHOLD need it. false:
                    # none, as a BlueROV2 under water without one (those modes refused, no home, lat/lon 0)
  home: [33.810313, -118.393867, 0.0, 185.0]  # lat deg, lon deg, the water surface's altitude (m above mean sea
                    # level), heading deg: ArduPilot's ArduSub autotest home off Redondo Beach, CA (--home sets it)
