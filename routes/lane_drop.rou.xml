<?xml version="1.0" encoding="UTF-8"?>
<!-- Lane drop: 3 lanes for 500 m, then 2 (the left lane ends at 496 m; speed limit
     33.33 m/s). The ego starts in the left lane, which it must leave in time for a gap in
     the middle lane, where two cars drive. departPos is SUMO's front bumper. -->
<routes>
    <!-- Ego: its speed and lane changes are ours (speed mode 0, lane-change mode 0, moveToXY). -->
    <vType id="ego_t" vClass="passenger" length="5.0" width="2.0" minGap="0" maxSpeed="60"
           accel="5" decel="9" emergencyDecel="9" sigma="0" color="0,160,160"/>
    <!-- HDVs: Krauss with driver imperfection (sigma), SL2015 sublane lane changing. Each HDV's
         desired speed is its speedFactor x the lane speed limit. -->
    <vType id="hdv_t" vClass="passenger" length="5.0" width="2.0" minGap="2.5" maxSpeed="60"
           accel="2.6" decel="4.5" emergencyDecel="9" sigma="0.5" tau="1.0" speedDev="0"
           carFollowModel="Krauss" laneChangeModel="SL2015" lcSublane="1.0" color="200,200,200"/>
    <route id="r" edges="e0 e1"/>
    <!-- Ego: left lane, 26 m/s, v_ref 28 m/s -->
    <vehicle id="ego" type="ego_t" route="r" depart="0" departPos="80" departLane="2" departSpeed="26" insertionChecks="none">
        <param key="v_ref" value="28"/>
        <param key="x_origin" value="0.0"/>
        <param key="control_period" value="0.1"/>
        <param key="sensing_radius" value="100"/>
        <param key="init_pos_jitter" value="5"/>
        <param key="init_speed_jitter" value="1.5"/>
        <param key="lane_policy" value="overtake"/>
        <param key="return_gap" value="10"/>
    </vehicle>
    <!-- middle lane: two cars 35 m apart around the ego -->
    <vehicle id="c1" type="hdv_t" route="r" depart="0" departPos="100" departLane="1" departSpeed="25" speedFactor="0.75" insertionChecks="none"/>
    <vehicle id="c2" type="hdv_t" route="r" depart="0" departPos="65" departLane="1" departSpeed="25" speedFactor="0.75" insertionChecks="none"/>
    <!-- right lane: a slower car ahead -->
    <vehicle id="c3" type="hdv_t" route="r" depart="0" departPos="150" departLane="0" departSpeed="22" speedFactor="0.66" insertionChecks="none"/>
</routes>
