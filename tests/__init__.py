"""The tests, grouped as the code is: a folder a package (firmware/ for firmware_sim, gcs/ for gcs_tools, the others
for uvsitl's), the whole vehicle as ground stations and hostile input meet it (conformance/, reliability/), the
repository's own files (project/), and the helpers they share (support/)."""
