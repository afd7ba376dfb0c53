<?xml version="1.0" encoding="UTF-8"?>
<!-- junctions map: a stream of cars both ways along Main Road, one every 4 s each way from SUMO time 0 to 45 s (the scenario warms SUMO up for 20 s) -->
<routes>
    <vType id="stream" accel="2.6" decel="4.5" length="4.5" maxSpeed="12"/>
    <flow id="east" type="stream" begin="0" end="45" period="4" departSpeed="max" departLane="best">
        <route edges="100#0 100#1 100#2"/>
    </flow>
    <flow id="west" type="stream" begin="2" end="45" period="4" departSpeed="max" departLane="best">
        <route edges="-100#2 -100#1 -100#0"/>
    </flow>
</routes>
