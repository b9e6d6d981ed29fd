<?xml version="1.0" encoding="UTF-8"?>
<!-- Three-lane highway, AV and five HDVs (paper: V2-V3 ahead blocking, V4 behind, V5 contesting lane changes, V6 approaching from the left front). The paper gives no positions: chosen here.
     Positions are footprint centres in the road frame (x from x_origin = 100 m along the edge);
     departPos is SUMO's front bumper, so departPos = 100 + x + 2.5. -->
<routes>
    <!-- Ego: its speed and lane changes are ours (speed mode 0, lane-change mode 0, moveToXY). -->
    <vType id="ego_t" vClass="passenger" length="5.0" width="2.0" minGap="0" maxSpeed="60"
           accel="5" decel="9" emergencyDecel="9" sigma="0" color="0,160,160"/>
    <!-- HDVs: Krauss with driver imperfection (sigma), SL2015 sublane lane changing. Each HDV's
         desired speed is its speedFactor x the 50 m/s lane speed limit. -->
    <vType id="hdv_t" vClass="passenger" length="5.0" width="2.0" minGap="2.5" maxSpeed="60"
           accel="2.6" decel="4.5" emergencyDecel="9" sigma="0.5" tau="1.0" speedDev="0"
           carFollowModel="Krauss" laneChangeModel="SL2015" lcSublane="1.0" color="200,200,200"/>
    <route id="r" edges="hw"/>
    <!-- AV (0, 5.25) m, 28 m/s, middle lane -->
    <vehicle id="ego" type="ego_t" route="r" depart="0" departPos="102.5" departLane="1" departSpeed="28" insertionChecks="none">
        <param key="v_ref" value="28"/>
        <param key="x_origin" value="100.0"/>
        <param key="control_period" value="0.1"/>
        <param key="sensing_radius" value="100"/>
        <!-- seeds > 0: each HDV's start position +-5 m and start/desired speed +-1.5 m/s (uniform) -->
        <param key="init_pos_jitter" value="5"/>
        <param key="init_speed_jitter" value="1.5"/>
        <param key="lane_policy" value="overtake"/>
        <param key="return_gap" value="10"/>
    </vehicle>
    <!-- V2 ahead in the ego lane (35, 5.25) m, 18 m/s: blocks -->
    <vehicle id="v2" type="hdv_t" route="r" depart="0" departPos="137.5" departLane="1" departSpeed="18" speedFactor="0.3600" insertionChecks="none"/>
    <!-- V3 ahead in the right lane (50, 1.75) m, 17 m/s: blocks the right-hand escape -->
    <vehicle id="v3" type="hdv_t" route="r" depart="0" departPos="152.5" departLane="0" departSpeed="17" speedFactor="0.3400" insertionChecks="none"/>
    <!-- V4 behind in the ego lane (-25, 5.25) m, 26 m/s: limits braking -->
    <vehicle id="v4" type="hdv_t" route="r" depart="0" departPos="77.5" departLane="1" departSpeed="26" speedFactor="0.5200" insertionChecks="none"/>
    <!-- V5 in the left lane just behind (-12, 8.75) m, 27 m/s: contests the lane change -->
    <vehicle id="v5" type="hdv_t" route="r" depart="0" departPos="90.5" departLane="2" departSpeed="27" speedFactor="0.5400" insertionChecks="none"/>
    <!-- V6 left front (110, 8.75) m, 20 m/s: the ego approaches it -->
    <vehicle id="v6" type="hdv_t" route="r" depart="0" departPos="212.5" departLane="2" departSpeed="20" speedFactor="0.4000" insertionChecks="none"/>
</routes>
