"""The vehicle as real ground stations see it: MAVSDK, pymavlink's and MAVProxy's FTP."""
