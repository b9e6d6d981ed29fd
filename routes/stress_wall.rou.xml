<?xml version="1.0" encoding="UTF-8"?>
<!-- Stress: a stopped car in every lane 250 m ahead (road x = 250 m), traffic beside and
     behind; the ego at 30 m/s must stop in its lane (road3, road x from x_origin = 100 m,
     departPos = 100 + x + 2.5). Avoidable: stopping from 30 m/s at 6 m/s^2 after a 0.6 s
     jerk-limited ramp takes 84 m; the ego senses the wall 150 m ahead. -->
<routes>
    <vType id="ego_t" vClass="passenger" length="5.0" width="2.0" minGap="0" maxSpeed="60"
           accel="5" decel="9" emergencyDecel="9" sigma="0" color="0,160,160"/>
    <vType id="hdv_t" vClass="passenger" length="5.0" width="2.0" minGap="2.5" maxSpeed="60"
           accel="2.6" decel="4.5" emergencyDecel="9" sigma="0.5" tau="1.0" speedDev="0"
           carFollowModel="Krauss" laneChangeModel="SL2015" lcSublane="1.0" color="200,200,200"/>
    <!-- stopped vehicles: a desired speed of 0.01 m/s; scenarios with them randomise the
         start positions only (init_speed_jitter 0), so that they start at rest -->
    <vType id="stopped_t" vClass="passenger" length="5.0" width="2.0" minGap="2.5" maxSpeed="0.01"
           accel="2.6" decel="9" emergencyDecel="9" sigma="0" speedDev="0" color="200,60,60"/>
    <route id="r" edges="hw"/>
    <vehicle id="ego" type="ego_t" route="r" depart="0" departPos="102.5" departLane="1" departSpeed="30" insertionChecks="none">
        <param key="v_ref" value="30"/>
        <param key="x_origin" value="100.0"/>
        <param key="control_period" value="0.1"/>
        <param key="sensing_radius" value="150"/>
        <param key="init_pos_jitter" value="5"/>
        <param key="init_speed_jitter" value="0"/>
        <param key="lane_policy" value="overtake"/>
    </vehicle>
    <vehicle id="w0" type="stopped_t" route="r" depart="0" departPos="352.5" departLane="0" departSpeed="0" speedFactor="0.0002" insertionChecks="none"/>
    <vehicle id="w1" type="stopped_t" route="r" depart="0" departPos="352.5" departLane="1" departSpeed="0" speedFactor="0.0002" insertionChecks="none"/>
    <vehicle id="w2" type="stopped_t" route="r" depart="0" departPos="352.5" departLane="2" departSpeed="0" speedFactor="0.0002" insertionChecks="none"/>
    <vehicle id="s0" type="hdv_t" route="r" depart="0" departPos="92.5" departLane="0" departSpeed="28" speedFactor="0.56" insertionChecks="none"/>
    <vehicle id="s2" type="hdv_t" route="r" depart="0" departPos="107.5" departLane="2" departSpeed="30" speedFactor="0.6" insertionChecks="none"/>
    <vehicle id="b1" type="hdv_t" route="r" depart="0" departPos="72.5" departLane="1" departSpeed="30" speedFactor="0.6" insertionChecks="none"/>
</routes>
