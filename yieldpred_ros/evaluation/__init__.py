"""Offline evaluation of each stage against its baseline (metrics as JSON sections + PNG plots)."""
