"""NGSIM I-80 trajectories: import, cleaning, overtaking segments, and replay in SUMO.

* :mod:`ngsim_import.reader` streams either published file layout into SI-unit tables;
* :mod:`ngsim_import.frame` is the one NGSIM-local -> SUMO-net frame mapping;
* :mod:`ngsim_import.clean` drops duplicates, reports gaps, rejects impossible jumps and
  smooths positions (Savitzky-Golay) before deriving speed and acceleration;
* :mod:`ngsim_import.dataset` writes / reads the partitioned Parquet dataset;
* :mod:`ngsim_import.segments` finds candidate overtaking segments;
* :mod:`ngsim_import.replay` replays recorded vehicles around a controlled ego;
* :mod:`ngsim_import.cli` adds ``erpf-sumo ngsim convert|segments`` and ``erpf-sumo replay``.

Importing the package does nothing else (submodules are imported on use).
"""
