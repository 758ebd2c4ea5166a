"""Visualisation: Rerun recordings, viser scenes, figures (heavy libraries load lazily)."""
