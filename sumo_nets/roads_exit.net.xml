<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-17T08:03:45.570620+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="roads_exit.nod.xml"/>
        <edge-files value="roads_exit.edg.xml"/>
        <connection-files value="roads_exit.con.xml"/>
    </input>

    <output>
        <precision value="4"/>
        <output-file value="../roads_exit.net.xml"/>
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

    <location netOffset="0.0000,0.0000" convBoundary="0.0000,-40.0000,1100.0000,10.5000" origBoundary="0.0000,-40.0000,1100.0000,10.5000" projParameter="!"/>

    <edge id=":x1_0" function="internal">
        <lane id=":x1_0_0" index="0" speed="29.1650" length="7.9583" width="3.5000" shape="596.0208,1.7500 603.9790,1.7062"/>
    </edge>
    <edge id=":x1_1" function="internal">
        <lane id=":x1_1_0" index="0" speed="33.3300" length="7.9971" width="3.5000" shape="596.0208,1.7500 603.9794,1.7500"/>
        <lane id=":x1_1_1" index="1" speed="33.3300" length="7.9971" width="3.5000" shape="596.0208,5.2500 604.0179,5.2500"/>
        <lane id=":x1_1_2" index="2" speed="33.3300" length="7.9971" width="3.5000" shape="596.0208,8.7500 604.0563,8.7500"/>
    </edge>

    <edge id="down" from="x1" to="x2" priority="-1">
        <lane id="down_0" index="0" speed="33.3300" length="495.9821" width="3.5000" shape="603.9794,1.7500 1100.0000,1.7500"/>
        <lane id="down_1" index="1" speed="33.3300" length="495.9821" width="3.5000" shape="604.0179,5.2500 1100.0000,5.2500"/>
        <lane id="down_2" index="2" speed="33.3300" length="495.9821" width="3.5000" shape="604.0563,8.7500 1100.0000,8.7500"/>
    </edge>
    <edge id="exit" from="x1" to="x3" priority="-1" spreadType="center" shape="600.0000,1.7500 650.0000,1.2000 700.0000,-0.5000 750.0000,-3.5000 800.0000,-8.0000 850.0000,-15.0000 880.0000,-40.0000">
        <lane id="exit_0" index="0" speed="25.0000" length="285.8836" width="3.5000" shape="603.9790,1.7062 650.0000,1.2000 700.0000,-0.5000 750.0000,-3.5000 800.0000,-8.0000 850.0000,-15.0000 880.0000,-40.0000"/>
    </edge>
    <edge id="up" from="x0" to="x1" priority="-1">
        <lane id="up_0" index="0" speed="33.3300" length="596.0208" width="3.5000" shape="0.0000,1.7500 596.0208,1.7500"/>
        <lane id="up_1" index="1" speed="33.3300" length="596.0208" width="3.5000" shape="0.0000,5.2500 596.0208,5.2500"/>
        <lane id="up_2" index="2" speed="33.3300" length="596.0208" width="3.5000" shape="0.0000,8.7500 596.0208,8.7500"/>
    </edge>

    <junction id="x0" type="dead_end" x="0.0000" y="10.5000" incLanes="" intLanes="" shape="0.0000,10.5000 0.0000,0.0000"/>
    <junction id="x1" type="priority" x="600.0000" y="10.5000" incLanes="up_0 up_1 up_2" intLanes=":x1_0_0 :x1_1_0 :x1_1_1 :x1_1_2" shape="604.0755,10.5000 603.9597,-0.0437 596.0208,0.0000 596.0208,10.5000">
        <request index="0" response="0000" foes="0000" cont="0"/>
        <request index="1" response="0000" foes="0000" cont="0"/>
        <request index="2" response="0000" foes="0000" cont="0"/>
        <request index="3" response="0000" foes="0000" cont="0"/>
    </junction>
    <junction id="x2" type="dead_end" x="1100.0000" y="10.5000" incLanes="down_0 down_1 down_2" intLanes="" shape="1100.0000,0.0000 1100.0000,10.5000"/>
    <junction id="x3" type="dead_end" x="880.0000" y="-40.0000" incLanes="exit_0" intLanes="" shape="878.8797,-41.3444 881.1203,-38.6556"/>

    <connection from="up" to="exit" fromLane="0" toLane="0" via=":x1_0_0" dir="s" state="M"/>
    <connection from="up" to="down" fromLane="0" toLane="0" via=":x1_1_0" dir="s" state="M"/>
    <connection from="up" to="down" fromLane="1" toLane="1" via=":x1_1_1" dir="s" state="M"/>
    <connection from="up" to="down" fromLane="2" toLane="2" via=":x1_1_2" dir="s" state="M"/>

    <connection from=":x1_0" to="exit" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":x1_1" to="down" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":x1_1" to="down" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":x1_1" to="down" fromLane="2" toLane="2" dir="s" state="M"/>

</net>
