<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-17T07:27:48.464743+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="roads_lanedrop.nod.xml"/>
        <edge-files value="roads_lanedrop.edg.xml"/>
        <connection-files value="roads_lanedrop.con.xml"/>
    </input>

    <output>
        <precision value="4"/>
        <output-file value="../roads_lanedrop.net.xml"/>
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

    <location netOffset="0.0000,0.0000" convBoundary="0.0000,7.0000,1000.0000,10.5000" origBoundary="0.0000,7.0000,1000.0000,10.5000" projParameter="!"/>

    <edge id=":n1_0" function="internal">
        <lane id=":n1_0_0" index="0" speed="33.3300" length="8.0000" width="3.5000" shape="496.0000,1.7500 504.0000,1.7500"/>
        <lane id=":n1_0_1" index="1" speed="33.3300" length="8.0000" width="3.5000" shape="496.0000,5.2500 504.0000,5.2500"/>
    </edge>

    <edge id="e0" from="n0" to="n1" priority="-1">
        <lane id="e0_0" index="0" speed="33.3300" length="496.0000" width="3.5000" shape="0.0000,1.7500 496.0000,1.7500"/>
        <lane id="e0_1" index="1" speed="33.3300" length="496.0000" width="3.5000" shape="0.0000,5.2500 496.0000,5.2500"/>
        <lane id="e0_2" index="2" speed="33.3300" length="496.0000" width="3.5000" shape="0.0000,8.7500 496.0000,8.7500"/>
    </edge>
    <edge id="e1" from="n1" to="n2" priority="-1" shape="500.0000,7.0000 1000.0000,7.0000">
        <lane id="e1_0" index="0" speed="33.3300" length="496.0000" width="3.5000" shape="504.0000,1.7500 1000.0000,1.7500"/>
        <lane id="e1_1" index="1" speed="33.3300" length="496.0000" width="3.5000" shape="504.0000,5.2500 1000.0000,5.2500"/>
    </edge>

    <junction id="n0" type="dead_end" x="0.0000" y="10.5000" incLanes="" intLanes="" shape="0.0000,10.5000 0.0000,0.0000"/>
    <junction id="n1" type="priority" x="500.0000" y="10.5000" incLanes="e0_0 e0_1 e0_2" intLanes=":n1_0_0 :n1_0_1" shape="504.0000,7.0000 504.0000,0.0000 496.0000,0.0000 496.0000,10.5000 499.0443,9.5926 500.9557,7.9074 502.1946,7.2593">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="n2" type="dead_end" x="1000.0000" y="7.0000" incLanes="e1_0 e1_1" intLanes="" shape="1000.0000,0.0000 1000.0000,7.0000"/>

    <connection from="e0" to="e1" fromLane="0" toLane="0" via=":n1_0_0" dir="s" state="M"/>
    <connection from="e0" to="e1" fromLane="1" toLane="1" via=":n1_0_1" dir="s" state="M"/>

    <connection from=":n1_0" to="e1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":n1_0" to="e1" fromLane="1" toLane="1" dir="s" state="M"/>

</net>
