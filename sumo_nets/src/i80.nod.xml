<?xml version="1.0" encoding="UTF-8"?>
<!-- NGSIM I-80 study section (eastbound, Emeryville CA), straightened along +x in the
     NGSIM local frame: x = Local_Y, y = 6 x 3.6576 m - Local_X (ngsim_import.frame).
     Mainline: six 12 ft (3.6576 m) lanes over 1650 ft (502.92 m). Its node line is the LEFT
     road edge (y = 21.9456 m, left of lane 1, the HOV lane): lanes spread to its right, so
     the right edge of lane 6 is y = 0. The Powell St on-ramp (NGSIM lane 7) lies right of
     lane 6 (its node line, its left edge, is y = 0) up to Local_Y = 720 ft (219.456 m). -->
<nodes>
    <node id="main_in" x="0" y="21.9456"/>
    <node id="main_out" x="502.92" y="21.9456"/>
    <node id="ramp_in" x="0" y="0"/>
    <node id="ramp_end" x="219.456" y="0"/>
</nodes>
