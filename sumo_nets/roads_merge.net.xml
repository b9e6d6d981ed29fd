<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-17T07:25:00.480117+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="roads_merge.nod.xml"/>
        <edge-files value="roads_merge.edg.xml"/>
        <connection-files value="roads_merge.con.xml"/>
    </input>

    <output>
        <output-file value="../roads_merge.net.xml"/>
    </output>

    <processing>
        <offset.disable-normalization value="true"/>
    </processing>

    <report>
        <no-warnings value="true"/>
    </report>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="0.00,-51.60,1250.00,9.60" origBoundary="0.00,-51.60,1250.00,9.60" projParameter="!"/>

    <edge id=":m1_0" function="internal">
        <lane id=":m1_0_0" index="0" speed="29.16" length="3.00" width="3.20" shape="498.50,-1.61 501.50,-1.60"/>
    </edge>
    <edge id=":m1_1" function="internal">
        <lane id=":m1_1_0" index="0" speed="33.33" length="3.00" width="3.20" shape="498.50,1.60 501.50,1.60"/>
        <lane id=":m1_1_1" index="1" speed="33.33" length="3.00" width="3.20" shape="498.50,4.80 501.50,4.80"/>
        <lane id=":m1_1_2" index="2" speed="33.33" length="3.00" width="3.20" shape="498.50,8.00 501.50,8.00"/>
    </edge>
    <edge id=":m2_0" function="internal">
        <lane id=":m2_0_0" index="0" speed="33.33" length="8.00" width="3.20" shape="746.00,1.60 754.00,1.60"/>
        <lane id=":m2_0_1" index="1" speed="33.33" length="8.00" width="3.20" shape="746.00,4.80 754.00,4.80"/>
        <lane id=":m2_0_2" index="2" speed="33.33" length="8.00" width="3.20" shape="746.00,8.00 754.00,8.00"/>
    </edge>

    <edge id="acc" from="m1" to="m2" priority="-1">
        <lane id="acc_0" index="0" speed="33.33" length="244.50" width="3.20" acceleration="1" shape="501.50,-1.60 746.00,-1.60"/>
        <lane id="acc_1" index="1" speed="33.33" length="244.50" width="3.20" shape="501.50,1.60 746.00,1.60"/>
        <lane id="acc_2" index="2" speed="33.33" length="244.50" width="3.20" shape="501.50,4.80 746.00,4.80"/>
        <lane id="acc_3" index="3" speed="33.33" length="244.50" width="3.20" shape="501.50,8.00 746.00,8.00"/>
    </edge>
    <edge id="down" from="m2" to="m3" priority="-1">
        <lane id="down_0" index="0" speed="33.33" length="496.00" width="3.20" shape="754.00,1.60 1250.00,1.60"/>
        <lane id="down_1" index="1" speed="33.33" length="496.00" width="3.20" shape="754.00,4.80 1250.00,4.80"/>
        <lane id="down_2" index="2" speed="33.33" length="496.00" width="3.20" shape="754.00,8.00 1250.00,8.00"/>
    </edge>
    <edge id="ramp" from="r0" to="m1" priority="-1" spreadType="center" shape="200.00,-51.60 210.00,-48.32 220.00,-45.16 230.00,-42.10 240.00,-39.16 250.00,-36.32 260.00,-33.60 270.00,-30.99 280.00,-28.49 290.00,-26.10 300.00,-23.82 310.00,-21.66 320.00,-19.60 330.00,-17.66 340.00,-15.82 350.00,-14.10 360.00,-12.49 370.00,-10.99 380.00,-9.60 390.00,-8.32 400.00,-7.16 410.00,-6.10 420.00,-5.16 430.00,-4.32 440.00,-3.60 450.00,-2.99 460.00,-2.49 470.00,-2.10 480.00,-1.82 490.00,-1.66 500.00,-1.60">
        <lane id="ramp_0" index="0" speed="25.00" length="303.96" width="3.20" shape="200.00,-51.60 210.00,-48.32 220.00,-45.16 230.00,-42.10 240.00,-39.16 250.00,-36.32 260.00,-33.60 270.00,-30.99 280.00,-28.49 290.00,-26.10 300.00,-23.82 310.00,-21.66 320.00,-19.60 330.00,-17.66 340.00,-15.82 350.00,-14.10 360.00,-12.49 370.00,-10.99 380.00,-9.60 390.00,-8.32 400.00,-7.16 410.00,-6.10 420.00,-5.16 430.00,-4.32 440.00,-3.60 450.00,-2.99 460.00,-2.49 470.00,-2.10 480.00,-1.82 490.00,-1.66 498.50,-1.61"/>
    </edge>
    <edge id="up" from="m0" to="m1" priority="-1">
        <lane id="up_0" index="0" speed="33.33" length="498.50" width="3.20" shape="0.00,1.60 498.50,1.60"/>
        <lane id="up_1" index="1" speed="33.33" length="498.50" width="3.20" shape="0.00,4.80 498.50,4.80"/>
        <lane id="up_2" index="2" speed="33.33" length="498.50" width="3.20" shape="0.00,8.00 498.50,8.00"/>
    </edge>

    <junction id="m0" type="dead_end" x="0.00" y="9.60" incLanes="" intLanes="" shape="0.00,9.60 0.00,-0.00"/>
    <junction id="m1" type="priority" x="500.00" y="9.60" incLanes="ramp_0 up_0 up_1 up_2" intLanes=":m1_0_0 :m1_1_0 :m1_1_1 :m1_1_2" shape="501.50,9.60 501.50,-3.20 498.50,-3.21 498.50,9.60">
        <request index="0" response="0000" foes="0000" cont="0"/>
        <request index="1" response="0000" foes="0000" cont="0"/>
        <request index="2" response="0000" foes="0000" cont="0"/>
        <request index="3" response="0000" foes="0000" cont="0"/>
    </junction>
    <junction id="m2" type="priority" x="750.00" y="9.60" incLanes="acc_0 acc_1 acc_2 acc_3" intLanes=":m2_0_0 :m2_0_1 :m2_0_2" shape="754.00,9.60 754.00,-0.00 750.97,-0.83 749.03,-2.37 747.79,-2.96 746.00,-3.20 746.00,9.60">
        <request index="0" response="000" foes="000" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="000" cont="0"/>
    </junction>
    <junction id="m3" type="dead_end" x="1250.00" y="9.60" incLanes="down_0 down_1 down_2" intLanes="" shape="1250.00,-0.00 1250.00,9.60"/>
    <junction id="r0" type="dead_end" x="200.00" y="-51.60" incLanes="" intLanes="" shape="199.50,-50.08 200.50,-53.12"/>

    <connection from="acc" to="down" fromLane="1" toLane="0" via=":m2_0_0" dir="s" state="M"/>
    <connection from="acc" to="down" fromLane="2" toLane="1" via=":m2_0_1" dir="s" state="M"/>
    <connection from="acc" to="down" fromLane="3" toLane="2" via=":m2_0_2" dir="s" state="M"/>
    <connection from="ramp" to="acc" fromLane="0" toLane="0" via=":m1_0_0" dir="s" state="M"/>
    <connection from="up" to="acc" fromLane="0" toLane="1" via=":m1_1_0" dir="s" state="M"/>
    <connection from="up" to="acc" fromLane="1" toLane="2" via=":m1_1_1" dir="s" state="M"/>
    <connection from="up" to="acc" fromLane="2" toLane="3" via=":m1_1_2" dir="s" state="M"/>

    <connection from=":m1_0" to="acc" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":m1_1" to="acc" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":m1_1" to="acc" fromLane="1" toLane="2" dir="s" state="M"/>
    <connection from=":m1_1" to="acc" fromLane="2" toLane="3" dir="s" state="M"/>
    <connection from=":m2_0" to="down" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":m2_0" to="down" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":m2_0" to="down" fromLane="2" toLane="2" dir="s" state="M"/>

</net>
