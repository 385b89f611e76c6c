"""firmware_sim.gcs: what a ground station sees and asks: link, streams, missions, FTP, refusals."""
