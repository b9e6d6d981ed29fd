"""Figures of the risk model (``erpf-sumo figures``): ellipse grid and field heatmaps."""

from __future__ import annotations
