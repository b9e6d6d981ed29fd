<?xml version="1.0" encoding="UTF-8"?>
<!-- The ramp's shape is its lane centre (a parabola, tangent to the acceleration lane at its
     start): y = -1.6 - 50 ((500 - x) / 300)^2. -->
<edges>
    <edge id="up" from="m0" to="m1" numLanes="3" speed="33.33" width="3.2" spreadType="right"/>
    <edge id="acc" from="m1" to="m2" numLanes="4" speed="33.33" width="3.2" spreadType="right"/>
    <edge id="down" from="m2" to="m3" numLanes="3" speed="33.33" width="3.2" spreadType="right"/>
    <edge id="ramp" from="r0" to="m1" numLanes="1" speed="25" width="3.2" spreadType="center"
          shape="200.0,-51.600 210.0,-48.322 220.0,-45.156 230.0,-42.100 240.0,-39.156 250.0,-36.322 260.0,-33.600 270.0,-30.989 280.0,-28.489 290.0,-26.100 300.0,-23.822 310.0,-21.656 320.0,-19.600 330.0,-17.656 340.0,-15.822 350.0,-14.100 360.0,-12.489 370.0,-10.989 380.0,-9.600 390.0,-8.322 400.0,-7.156 410.0,-6.100 420.0,-5.156 430.0,-4.322 440.0,-3.600 450.0,-2.989 460.0,-2.489 470.0,-2.100 480.0,-1.822 490.0,-1.656 500.0,-1.600"/>
</edges>
