<?xml version="1.0" encoding="UTF-8"?>
<!-- junctions map: oncoming cars west along Main Road, one every 4 s from SUMO time 0 to 40 s (the scenario
     warms SUMO up for 20 s), against the ego's left turn into Side Street -->
<routes>
    <vType id="stream" accel="2.6" decel="4.5" length="4.5" maxSpeed="12"/>
    <flow id="west" type="stream" begin="0" end="40" period="4" departSpeed="max" departLane="best">
        <route edges="-100#2 -100#1 -100#0"/>
    </flow>
</routes>
