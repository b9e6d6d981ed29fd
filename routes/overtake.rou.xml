<?xml version="1.0" encoding="UTF-8"?>
<!-- Overtake (paper scenario 2): one slow leader ahead; the AV overtakes in lane 1 and returns. The paper gives no numbers: AV (0, 1.75) 30 m/s, LV (40, 1.75) 15 m/s chosen here.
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
    <!-- AV (0, 1.75) m, 30 m/s -->
    <vehicle id="ego" type="ego_t" route="r" depart="0" departPos="102.5" departLane="0" departSpeed="30" insertionChecks="none">
        <param key="v_ref" value="30"/>
        <param key="x_origin" value="100.0"/>
        <param key="control_period" value="0.1"/>
        <param key="sensing_radius" value="100"/>
        <!-- seeds > 0: each HDV's start position +-5 m and start/desired speed +-1.5 m/s (uniform) -->
        <param key="init_pos_jitter" value="5"/>
        <param key="init_speed_jitter" value="1.5"/>
        <param key="lane_policy" value="overtake"/>
        <param key="return_gap" value="10"/>
    </vehicle>
    <!-- slow leader LV (40, 1.75) m, 15 m/s -->
    <vehicle id="lv" type="hdv_t" route="r" depart="0" departPos="142.5" departLane="0" departSpeed="15" speedFactor="0.3000" insertionChecks="none"/>
</routes>
