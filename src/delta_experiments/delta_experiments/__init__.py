"""The paper's experiments (Tables 3-6, Figs. 7-14, offline runs through delta_sim.offline) and the fault-injection suite of the running stack (faults)."""
