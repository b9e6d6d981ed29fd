<?xml version="1.0" encoding="UTF-8"?>
<!-- Merge: 3 lanes -> 4-lane acceleration edge fed by a 1-lane on-ramp -> 3 lanes (lanes
     3.2 m, speed limit 33.33 m/s, ramp 25 m/s). The ego drives the right-hand lane of the
     mainline; ramp vehicles merge into it ahead of and beside the ego. SUMO renumbers the
     lanes on the acceleration edge (the ego's lane 0 continues as acc_1): the road frame
     follows the connections, not the indices. -->
<routes>
    <!-- Ego: its speed and lane changes are ours (speed mode 0, lane-change mode 0, moveToXY). -->
    <vType id="ego_t" vClass="passenger" length="5.0" width="2.0" minGap="0" maxSpeed="60"
           accel="5" decel="9" emergencyDecel="9" sigma="0" color="0,160,160"/>
    <!-- HDVs: Krauss with driver imperfection (sigma), SL2015 sublane lane changing. Each HDV's
         desired speed is its speedFactor x the lane speed limit. -->
    <vType id="hdv_t" vClass="passenger" length="5.0" width="2.0" minGap="2.5" maxSpeed="60"
           accel="2.6" decel="4.5" emergencyDecel="9" sigma="0.5" tau="1.0" speedDev="0"
           carFollowModel="Krauss" laneChangeModel="SL2015" lcSublane="1.0" color="200,200,200"/>
    <route id="main" edges="up acc down"/>
    <route id="onramp" edges="ramp acc down"/>
    <!-- Ego: right-hand mainline lane, 26 m/s, v_ref 28 m/s -->
    <vehicle id="ego" type="ego_t" route="main" depart="0" departPos="60" departLane="0" departSpeed="26" insertionChecks="none">
        <param key="v_ref" value="28"/>
        <param key="x_origin" value="0.0"/>
        <param key="control_period" value="0.1"/>
        <param key="sensing_radius" value="100"/>
        <param key="init_pos_jitter" value="5"/>
        <param key="init_speed_jitter" value="1.5"/>
        <param key="lane_policy" value="overtake"/>
        <param key="return_gap" value="10"/>
    </vehicle>
    <!-- mainline traffic: middle lane beside and ahead, left lane ahead -->
    <vehicle id="m1" type="hdv_t" route="main" depart="0" departPos="75" departLane="1" departSpeed="27" speedFactor="0.81" insertionChecks="none"/>
    <vehicle id="m2" type="hdv_t" route="main" depart="0" departPos="140" departLane="2" departSpeed="29" speedFactor="0.87" insertionChecks="none"/>
    <!-- ramp vehicles: they reach the acceleration lane with or just ahead of the ego -->
    <vehicle id="r1" type="hdv_t" route="onramp" depart="0" departPos="60" departLane="0" departSpeed="22" speedFactor="0.96" insertionChecks="none"/>
    <vehicle id="r2" type="hdv_t" route="onramp" depart="0" departPos="20" departLane="0" departSpeed="22" speedFactor="0.96" insertionChecks="none"/>
    <vehicle id="r3" type="hdv_t" route="onramp" depart="3" departPos="0" departLane="0" departSpeed="20" speedFactor="0.92" insertionChecks="none"/>
</routes>
