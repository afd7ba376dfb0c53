"""Vehicle: loading, checking and stepping an FMI Co-Simulation FMU with fmpy."""
