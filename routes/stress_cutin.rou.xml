<?xml version="1.0" encoding="UTF-8"?>
<!-- Stress: a cut-in at a short gap. On the lane-drop road (3 lanes, the left one ends at
     496 m), a car in the ending left lane 7 m ahead (bumper gap) of the ego, 2 m/s slower,
     must merge into the ego's lane before 496 m. Avoidable: at 2 m/s closing speed the ego
     keeps the gap by braking at under 1 m/s^2. departPos along the lane (x_origin 0). -->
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
    <route id="r" edges="e0 e1"/>
    <vehicle id="ego" type="ego_t" route="r" depart="0" departPos="380" departLane="1" departSpeed="25" insertionChecks="none">
        <param key="v_ref" value="25"/>
        <param key="x_origin" value="0.0"/>
        <param key="control_period" value="0.1"/>
        <param key="sensing_radius" value="150"/>
        <param key="init_pos_jitter" value="2"/>
        <param key="init_speed_jitter" value="1"/>
        <param key="lane_policy" value="keep"/>
    </vehicle>
    <vehicle id="cut" type="hdv_t" route="r" depart="0" departPos="392" departLane="2" departSpeed="23" speedFactor="0.69" insertionChecks="none"/>
    <vehicle id="r0" type="hdv_t" route="r" depart="0" departPos="385" departLane="0" departSpeed="25" speedFactor="0.75" insertionChecks="none"/>
</routes>
