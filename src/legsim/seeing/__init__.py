"""Seeing a run: plots, video, the browser report and the live viewer."""
