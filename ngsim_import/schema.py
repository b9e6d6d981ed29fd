"""NGSIM column names, the two published file layouts, and the units of the cleaned dataset.

NGSIM publishes the trajectory data in two layouts:

* the data portal's CSV, with a header row of NGSIM names (``Vehicle_ID, Frame_ID, ...``), in
  any column order, possibly with the extra columns ``Location, O_Zone, D_Zone, Int_ID,
  Section_ID, Direction, Movement`` and with some names in other capitalisations
  (``v_length``);
* the original per-period text files (``trajectories-0400-0415.txt``): 18 columns in the
  fixed order :data:`TEXT_COLUMNS`, no header, separated by runs of spaces (or by commas).
"""

from __future__ import annotations

FT = 0.3048
"""One foot [m]."""

#: The 18 columns of the original text files, in file order.
TEXT_COLUMNS: tuple[str, ...] = (
    "Vehicle_ID",
    "Frame_ID",
    "Total_Frames",
    "Global_Time",
    "Local_X",
    "Local_Y",
    "Global_X",
    "Global_Y",
    "v_Length",
    "v_Width",
    "v_Class",
    "v_Vel",
    "v_Acc",
    "Lane_ID",
    "Preceding",
    "Following",
    "Space_Headway",
    "Time_Headway",
)

#: Columns a file must have (the rest are filled with nulls when absent).
REQUIRED: tuple[str, ...] = (
    "Vehicle_ID",
    "Frame_ID",
    "Global_Time",
    "Local_X",
    "Local_Y",
    "v_Length",
    "v_Width",
    "v_Class",
    "Lane_ID",
)

#: NGSIM vehicle classes (v_Class).
VEHICLE_CLASSES: dict[int, str] = {1: "motorcycle", 2: "auto", 3: "truck"}

#: Lane_ID values of I-80: 1 leftmost (HOV) ... 6 rightmost mainline, 7 the on-ramp.
I80_LANES: range = range(1, 8)

#: Extra columns of the data-portal CSV; ``Location`` is used to filter, the others ignored.
PORTAL_EXTRA: tuple[str, ...] = (
    "Location",
    "O_Zone",
    "D_Zone",
    "Int_ID",
    "Section_ID",
    "Direction",
    "Movement",
)

#: Integer NGSIM columns (everything else in TEXT_COLUMNS is a float).
INT_COLUMNS: frozenset[str] = frozenset(
    {
        "Vehicle_ID",
        "Frame_ID",
        "Total_Frames",
        "Global_Time",
        "v_Class",
        "Lane_ID",
        "Preceding",
        "Following",
    }
)

#: Units of the columns of the raw frame returned by :func:`ngsim_import.reader.read_ngsim`
#: (SI, converted on reading).
RAW_UNITS: dict[str, str] = {
    "vehicle_id": "1",
    "frame": "1 (0.1 s per frame in the original data)",
    "t": "s since the Unix epoch (Global_Time / 1000)",
    "local_x": "m, lateral, front centre, from the left edge of the section",
    "local_y": "m, longitudinal, front centre, from the entry of the section",
    "global_x": "m (CA State Plane, converted from ft)",
    "global_y": "m (CA State Plane, converted from ft)",
    "length": "m",
    "width": "m",
    "v_class": "1 motorcycle, 2 auto, 3 truck",
    "v_raw": "m/s (NGSIM v_Vel: noisy, clipped; reference only)",
    "a_raw": "m/s^2 (NGSIM v_Acc: noisy, clipped at 11.2 ft/s^2; reference only)",
    "lane_id": "1 leftmost (HOV) ... 6 rightmost mainline, 7 on-ramp",
    "preceding": "vehicle id, 0 none",
    "following": "vehicle id, 0 none",
    "space_headway": "m",
    "time_headway": "s",
    "total_frames": "1",
    "period": "study period label, e.g. 0400-0415",
}

#: NGSIM name -> (name in the raw frame, scale to SI).
RENAME: dict[str, tuple[str, float]] = {
    "Vehicle_ID": ("vehicle_id", 1.0),
    "Frame_ID": ("frame", 1.0),
    "Total_Frames": ("total_frames", 1.0),
    "Global_Time": ("t", 1e-3),
    "Local_X": ("local_x", FT),
    "Local_Y": ("local_y", FT),
    "Global_X": ("global_x", FT),
    "Global_Y": ("global_y", FT),
    "v_Length": ("length", FT),
    "v_Width": ("width", FT),
    "v_Class": ("v_class", 1.0),
    "v_Vel": ("v_raw", FT),
    "v_Acc": ("a_raw", FT),
    "Lane_ID": ("lane_id", 1.0),
    "Preceding": ("preceding", 1.0),
    "Following": ("following", 1.0),
    "Space_Headway": ("space_headway", FT),
    "Time_Headway": ("time_headway", 1.0),
}

#: Units of the cleaned dataset's columns (also written into the Parquet schema metadata).
DATASET_UNITS: dict[str, str] = {
    "period": "study period label, e.g. 0400-0415 (partition key)",
    "bucket": "floor(t / BUCKET_S), BUCKET_S = 60 s (partition key)",
    "vehicle_id": "1",
    "track": "1; 0-based piece of the vehicle's record between gaps or rejected jumps",
    "frame": "1",
    "t": "s since the Unix epoch",
    "x": "m, SUMO net frame, front centre, smoothed (Savitzky-Golay)",
    "y": "m, SUMO net frame, front centre, smoothed (Savitzky-Golay)",
    "x_raw": "m, SUMO net frame, front centre, as recorded",
    "y_raw": "m, SUMO net frame, front centre, as recorded",
    "vx": "m/s, d x / d t of the smoothed fit",
    "vy": "m/s, d y / d t of the smoothed fit",
    "ax": "m/s^2, d2 x / d t2 of the smoothed fit",
    "v_raw": "m/s, NGSIM v_Vel (reference only)",
    "a_raw": "m/s^2, NGSIM v_Acc (reference only)",
    "lane_id": "1 leftmost (HOV) ... 6 rightmost mainline, 7 on-ramp",
    "v_class": "1 motorcycle, 2 auto, 3 truck",
    "length": "m",
    "width": "m",
    "preceding": "vehicle id, 0 none",
    "following": "vehicle id, 0 none",
    "space_headway": "m",
    "time_headway": "s",
}
