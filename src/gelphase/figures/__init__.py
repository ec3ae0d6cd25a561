"""Figures: one small function per figure, each returning a matplotlib figure."""
