<?xml version="1.0" encoding="UTF-8"?>
<!-- Stress: the tail of a slow queue (5 m/s) in every lane 150 m ahead, approached at
     30 m/s. Avoidable: slowing from 30 to 5 m/s at 6 m/s^2 after a 0.6 s ramp takes 90 m
     while the queue moves 16 m; the ego senses it 150 m ahead. -->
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
        <param key="init_speed_jitter" value="1.5"/>
        <param key="lane_policy" value="overtake"/>
    </vehicle>
    <vehicle id="q0a" type="hdv_t" route="r" depart="0" departPos="252.5" departLane="0" departSpeed="5" speedFactor="0.1" insertionChecks="none"/>
    <vehicle id="q0b" type="hdv_t" route="r" depart="0" departPos="265.5" departLane="0" departSpeed="5" speedFactor="0.1" insertionChecks="none"/>
    <vehicle id="q1a" type="hdv_t" route="r" depart="0" departPos="252.5" departLane="1" departSpeed="5" speedFactor="0.1" insertionChecks="none"/>
    <vehicle id="q1b" type="hdv_t" route="r" depart="0" departPos="265.5" departLane="1" departSpeed="5" speedFactor="0.1" insertionChecks="none"/>
    <vehicle id="q2a" type="hdv_t" route="r" depart="0" departPos="252.5" departLane="2" departSpeed="5" speedFactor="0.1" insertionChecks="none"/>
    <vehicle id="q2b" type="hdv_t" route="r" depart="0" departPos="265.5" departLane="2" departSpeed="5" speedFactor="0.1" insertionChecks="none"/>
</routes>
