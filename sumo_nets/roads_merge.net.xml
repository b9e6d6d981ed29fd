<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-17T07:27:49.079429+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="roads_merge.nod.xml"/>
        <edge-files value="roads_merge.edg.xml"/>
        <connection-files value="roads_merge.con.xml"/>
    </input>

    <output>
        <precision value="4"/>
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

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.5000" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.0000,0.0000" convBoundary="0.0000,-51.6000,1250.0000,9.6000" origBoundary="0.0000,-51.6000,1250.0000,9.6000" projParameter="!"/>

    <edge id=":m1_0" function="internal">
        <lane id=":m1_0_0" index="0" speed="29.1650" length="3.0000" width="3.2000" shape="498.4996,-1.6084 501.4996,-1.6000"/>
    </edge>
    <edge id=":m1_1" function="internal">
        <lane id=":m1_1_0" index="0" speed="33.3300" length="3.0000" width="3.2000" shape="498.4996,1.6000 501.4996,1.6000"/>
        <lane id=":m1_1_1" index="1" speed="33.3300" length="3.0000" width="3.2000" shape="498.4996,4.8000 501.4996,4.8000"/>
        <lane id=":m1_1_2" index="2" speed="33.3300" length="3.0000" width="3.2000" shape="498.4996,8.0000 501.4996,8.0000"/>
    </edge>
    <edge id=":m2_0" function="internal">
        <lane id=":m2_0_0" index="0" speed="33.3300" length="8.0000" width="3.2000" shape="746.0000,1.6000 754.0000,1.6000"/>
        <lane id=":m2_0_1" index="1" speed="33.3300" length="8.0000" width="3.2000" shape="746.0000,4.8000 754.0000,4.8000"/>
        <lane id=":m2_0_2" index="2" speed="33.3300" length="8.0000" width="3.2000" shape="746.0000,8.0000 754.0000,8.0000"/>
    </edge>

    <edge id="acc" from="m1" to="m2" priority="-1">
        <lane id="acc_0" index="0" speed="33.3300" length="244.5004" width="3.2000" acceleration="1" shape="501.4996,-1.6000 746.0000,-1.6000"/>
        <lane id="acc_1" index="1" speed="33.3300" length="244.5004" width="3.2000" shape="501.4996,1.6000 746.0000,1.6000"/>
        <lane id="acc_2" index="2" speed="33.3300" length="244.5004" width="3.2000" shape="501.4996,4.8000 746.0000,4.8000"/>
        <lane id="acc_3" index="3" speed="33.3300" length="244.5004" width="3.2000" shape="501.4996,8.0000 746.0000,8.0000"/>
    </edge>
    <edge id="down" from="m2" to="m3" priority="-1">
        <lane id="down_0" index="0" speed="33.3300" length="496.0000" width="3.2000" shape="754.0000,1.6000 1250.0000,1.6000"/>
        <lane id="down_1" index="1" speed="33.3300" length="496.0000" width="3.2000" shape="754.0000,4.8000 1250.0000,4.8000"/>
        <lane id="down_2" index="2" speed="33.3300" length="496.0000" width="3.2000" shape="754.0000,8.0000 1250.0000,8.0000"/>
    </edge>
    <edge id="ramp" from="r0" to="m1" priority="-1" spreadType="center" shape="200.0000,-51.6000 210.0000,-48.3220 220.0000,-45.1560 230.0000,-42.1000 240.0000,-39.1560 250.0000,-36.3220 260.0000,-33.6000 270.0000,-30.9890 280.0000,-28.4890 290.0000,-26.1000 300.0000,-23.8220 310.0000,-21.6560 320.0000,-19.6000 330.0000,-17.6560 340.0000,-15.8220 350.0000,-14.1000 360.0000,-12.4890 370.0000,-10.9890 380.0000,-9.6000 390.0000,-8.3220 400.0000,-7.1560 410.0000,-6.1000 420.0000,-5.1560 430.0000,-4.3220 440.0000,-3.6000 450.0000,-2.9890 460.0000,-2.4890 470.0000,-2.1000 480.0000,-1.8220 490.0000,-1.6560 500.0000,-1.6000">
        <lane id="ramp_0" index="0" speed="25.0000" length="303.9646" width="3.2000" shape="200.0000,-51.6000 210.0000,-48.3220 220.0000,-45.1560 230.0000,-42.1000 240.0000,-39.1560 250.0000,-36.3220 260.0000,-33.6000 270.0000,-30.9890 280.0000,-28.4890 290.0000,-26.1000 300.0000,-23.8220 310.0000,-21.6560 320.0000,-19.6000 330.0000,-17.6560 340.0000,-15.8220 350.0000,-14.1000 360.0000,-12.4890 370.0000,-10.9890 380.0000,-9.6000 390.0000,-8.3220 400.0000,-7.1560 410.0000,-6.1000 420.0000,-5.1560 430.0000,-4.3220 440.0000,-3.6000 450.0000,-2.9890 460.0000,-2.4890 470.0000,-2.1000 480.0000,-1.8220 490.0000,-1.6560 498.4996,-1.6084"/>
    </edge>
    <edge id="up" from="m0" to="m1" priority="-1">
        <lane id="up_0" index="0" speed="33.3300" length="498.4996" width="3.2000" shape="0.0000,1.6000 498.4996,1.6000"/>
        <lane id="up_1" index="1" speed="33.3300" length="498.4996" width="3.2000" shape="0.0000,4.8000 498.4996,4.8000"/>
        <lane id="up_2" index="2" speed="33.3300" length="498.4996" width="3.2000" shape="0.0000,8.0000 498.4996,8.0000"/>
    </edge>

    <junction id="m0" type="dead_end" x="0.0000" y="9.6000" incLanes="" intLanes="" shape="0.0000,9.6000 0.0000,-0.0000"/>
    <junction id="m1" type="priority" x="500.0000" y="9.6000" incLanes="ramp_0 up_0 up_1 up_2" intLanes=":m1_0_0 :m1_1_0 :m1_1_1 :m1_1_2" shape="501.4996,9.6000 501.4996,-3.2000 498.4996,-3.2084 498.4996,9.6000">
        <request index="0" response="0000" foes="0000" cont="0"/>
        <request index="1" response="0000" foes="0000" cont="0"/>
        <request index="2" response="0000" foes="0000" cont="0"/>
        <request index="3" response="0000" foes="0000" cont="0"/>
    </junction>
    <junction id="m2" type="priority" x="750.0000" y="9.6000" incLanes="acc_0 acc_1 acc_2 acc_3" intLanes=":m2_0_0 :m2_0_1 :m2_0_2" shape="754.0000,9.6000 754.0000,-0.0000 750.9686,-0.8296 749.0314,-2.3704 747.7893,-2.9630 746.0000,-3.2000 746.0000,9.6000">
        <request index="0" response="000" foes="000" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="000" cont="0"/>
    </junction>
    <junction id="m3" type="dead_end" x="1250.0000" y="9.6000" incLanes="down_0 down_1 down_2" intLanes="" shape="1250.0000,-0.0000 1250.0000,9.6000"/>
    <junction id="r0" type="dead_end" x="200.0000" y="-51.6000" incLanes="" intLanes="" shape="199.5016,-50.0796 200.4984,-53.1204"/>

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
