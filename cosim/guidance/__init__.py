"""Guidance: safety matrix, dynamical Dijkstra, smoothing, path metrics. Pure; imports only world."""
