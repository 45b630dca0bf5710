"""The JSBSim twin: the aircraft and FCS XML writers (model), the initialisation files and scripts
(scripts), the backend, script replay on the native plant (replay) and the cross-check."""
