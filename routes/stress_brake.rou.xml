<?xml version="1.0" encoding="UTF-8"?>
<!-- Stress: the leader 35 m ahead (bumper gap) brakes at 8 m/s^2 to a stop at road x = 180 m,
     with cars on both sides; all at 25 m/s. Avoidable: the leader stops in 39 m, the ego
     (6 m/s^2 after a 0.6 s ramp) in 60 m, which leaves 35 + 39 - 60 = 14 m. -->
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
    <vType id="braking_t" vClass="passenger" length="5.0" width="2.0" minGap="2.5" maxSpeed="60"
           accel="2.6" decel="8" emergencyDecel="9" sigma="0" speedDev="0" color="200,60,60"/>
    <route id="r" edges="hw"/>
    <vehicle id="ego" type="ego_t" route="r" depart="0" departPos="102.5" departLane="1" departSpeed="25" insertionChecks="none">
        <param key="v_ref" value="25"/>
        <param key="x_origin" value="100.0"/>
        <param key="control_period" value="0.1"/>
        <param key="sensing_radius" value="150"/>
        <param key="init_pos_jitter" value="5"/>
        <param key="init_speed_jitter" value="1.5"/>
        <param key="lane_policy" value="overtake"/>
    </vehicle>
    <vehicle id="lead" type="braking_t" route="r" depart="0" departPos="142.5" departLane="1" departSpeed="25" speedFactor="0.5" insertionChecks="none"><stop lane="hw_1" endPos="282.5" duration="100"/></vehicle>
    <vehicle id="s0" type="hdv_t" route="r" depart="0" departPos="107.5" departLane="0" departSpeed="25" speedFactor="0.5" insertionChecks="none"/>
    <vehicle id="s2" type="hdv_t" route="r" depart="0" departPos="97.5" departLane="2" departSpeed="25" speedFactor="0.5" insertionChecks="none"/>
</routes>
