<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-17T07:27:47.586813+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="roads_chain.nod.xml"/>
        <edge-files value="roads_chain.edg.xml"/>
    </input>

    <output>
        <precision value="4"/>
        <output-file value="../roads_chain.net.xml"/>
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

    <location netOffset="0.0000,0.0000" convBoundary="0.0000,10.5000,1200.0000,10.5000" origBoundary="0.0000,10.5000,1200.0000,10.5000" projParameter="!"/>

    <edge id=":n1_0" function="internal">
        <lane id=":n1_0_0" index="0" speed="33.3300" length="0.1000" width="3.5000" shape="400.0000,1.7500 400.0000,1.7500"/>
        <lane id=":n1_0_1" index="1" speed="33.3300" length="0.1000" width="3.5000" shape="400.0000,5.2500 400.0000,5.2500"/>
        <lane id=":n1_0_2" index="2" speed="33.3300" length="0.1000" width="3.5000" shape="400.0000,8.7500 400.0000,8.7500"/>
    </edge>
    <edge id=":n2_0" function="internal">
        <lane id=":n2_0_0" index="0" speed="33.3300" length="0.1000" width="3.5000" shape="800.0000,1.7500 800.0000,1.7500"/>
        <lane id=":n2_0_1" index="1" speed="33.3300" length="0.1000" width="3.5000" shape="800.0000,5.2500 800.0000,5.2500"/>
        <lane id=":n2_0_2" index="2" speed="33.3300" length="0.1000" width="3.5000" shape="800.0000,8.7500 800.0000,8.7500"/>
    </edge>

    <edge id="e0" from="n0" to="n1" priority="-1">
        <lane id="e0_0" index="0" speed="33.3300" length="400.0000" width="3.5000" shape="0.0000,1.7500 400.0000,1.7500"/>
        <lane id="e0_1" index="1" speed="33.3300" length="400.0000" width="3.5000" shape="0.0000,5.2500 400.0000,5.2500"/>
        <lane id="e0_2" index="2" speed="33.3300" length="400.0000" width="3.5000" shape="0.0000,8.7500 400.0000,8.7500"/>
    </edge>
    <edge id="e1" from="n1" to="n2" priority="-1">
        <lane id="e1_0" index="0" speed="33.3300" length="400.0000" width="3.5000" shape="400.0000,1.7500 800.0000,1.7500"/>
        <lane id="e1_1" index="1" speed="33.3300" length="400.0000" width="3.5000" shape="400.0000,5.2500 800.0000,5.2500"/>
        <lane id="e1_2" index="2" speed="33.3300" length="400.0000" width="3.5000" shape="400.0000,8.7500 800.0000,8.7500"/>
    </edge>
    <edge id="e2" from="n2" to="n3" priority="-1">
        <lane id="e2_0" index="0" speed="33.3300" length="400.0000" width="3.5000" shape="800.0000,1.7500 1200.0000,1.7500"/>
        <lane id="e2_1" index="1" speed="33.3300" length="400.0000" width="3.5000" shape="800.0000,5.2500 1200.0000,5.2500"/>
        <lane id="e2_2" index="2" speed="33.3300" length="400.0000" width="3.5000" shape="800.0000,8.7500 1200.0000,8.7500"/>
    </edge>

    <junction id="n0" type="dead_end" x="0.0000" y="10.5000" incLanes="" intLanes="" shape="0.0000,10.5000 0.0000,-0.0000"/>
    <junction id="n1" type="priority" x="400.0000" y="10.5000" incLanes="e0_0 e0_1 e0_2" intLanes=":n1_0_0 :n1_0_1 :n1_0_2" shape="400.0000,10.5000 400.0000,-0.0000 400.0000,10.5000">
        <request index="0" response="000" foes="000" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="000" cont="0"/>
    </junction>
    <junction id="n2" type="priority" x="800.0000" y="10.5000" incLanes="e1_0 e1_1 e1_2" intLanes=":n2_0_0 :n2_0_1 :n2_0_2" shape="800.0000,10.5000 800.0000,-0.0000 800.0000,10.5000">
        <request index="0" response="000" foes="000" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="000" cont="0"/>
    </junction>
    <junction id="n3" type="dead_end" x="1200.0000" y="10.5000" incLanes="e2_0 e2_1 e2_2" intLanes="" shape="1200.0000,-0.0000 1200.0000,10.5000"/>

    <connection from="e0" to="e1" fromLane="0" toLane="0" via=":n1_0_0" dir="s" state="M"/>
    <connection from="e0" to="e1" fromLane="1" toLane="1" via=":n1_0_1" dir="s" state="M"/>
    <connection from="e0" to="e1" fromLane="2" toLane="2" via=":n1_0_2" dir="s" state="M"/>
    <connection from="e1" to="e2" fromLane="0" toLane="0" via=":n2_0_0" dir="s" state="M"/>
    <connection from="e1" to="e2" fromLane="1" toLane="1" via=":n2_0_1" dir="s" state="M"/>
    <connection from="e1" to="e2" fromLane="2" toLane="2" via=":n2_0_2" dir="s" state="M"/>

    <connection from=":n1_0" to="e1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":n1_0" to="e1" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":n1_0" to="e1" fromLane="2" toLane="2" dir="s" state="M"/>
    <connection from=":n2_0" to="e2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":n2_0" to="e2" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":n2_0" to="e2" fromLane="2" toLane="2" dir="s" state="M"/>

</net>
