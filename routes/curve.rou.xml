<?xml version="1.0" encoding="UTF-8"?>
<!-- Curve: a 3-lane left-hand curve of R = 1000 m (1.2 km, speed limit 33.33 m/s). A slow
     leader ahead of the ego in the middle lane and traffic either side: the ego overtakes in
     the curve, on the curved road frame. departPos is SUMO's front bumper along the lane. -->
<routes>
    <!-- Ego: its speed and lane changes are ours (speed mode 0, lane-change mode 0, moveToXY). -->
    <vType id="ego_t" vClass="passenger" length="5.0" width="2.0" minGap="0" maxSpeed="60"
           accel="5" decel="9" emergencyDecel="9" sigma="0" color="0,160,160"/>
    <!-- HDVs: Krauss with driver imperfection (sigma), SL2015 sublane lane changing. Each HDV's
         desired speed is its speedFactor x the lane speed limit. -->
    <vType id="hdv_t" vClass="passenger" length="5.0" width="2.0" minGap="2.5" maxSpeed="60"
           accel="2.6" decel="4.5" emergencyDecel="9" sigma="0.5" tau="1.0" speedDev="0"
           carFollowModel="Krauss" laneChangeModel="SL2015" lcSublane="1.0" color="200,200,200"/>
    <route id="r" edges="curve"/>
    <!-- Ego: middle lane, 28 m/s; v_ref from the speed limit (33.33 m/s x speedFactor 0.9) -->
    <vehicle id="ego" type="ego_t" route="r" depart="0" departPos="100" departLane="1" departSpeed="28" speedFactor="0.9" insertionChecks="none">
        <param key="x_origin" value="0.0"/>
        <param key="control_period" value="0.1"/>
        <param key="sensing_radius" value="100"/>
        <param key="init_pos_jitter" value="5"/>
        <param key="init_speed_jitter" value="1.5"/>
        <param key="lane_policy" value="overtake"/>
        <param key="return_gap" value="10"/>
    </vehicle>
    <!-- slow leader in the ego's lane, 45 m ahead, 18 m/s -->
    <vehicle id="lv" type="hdv_t" route="r" depart="0" departPos="145" departLane="1" departSpeed="18" speedFactor="0.54" insertionChecks="none"/>
    <!-- right lane: a car 20 m ahead at 22 m/s -->
    <vehicle id="r1" type="hdv_t" route="r" depart="0" departPos="120" departLane="0" departSpeed="22" speedFactor="0.66" insertionChecks="none"/>
    <!-- left lane: a faster car 30 m behind at 31 m/s -->
    <vehicle id="l1" type="hdv_t" route="r" depart="0" departPos="70" departLane="2" departSpeed="31" speedFactor="0.93" insertionChecks="none"/>
</routes>
