<?xml version="1.0" encoding="UTF-8"?>
<!-- junctions map: cars in the roundabout, entering from the west arm and going round past the Side Street entry to the north exit
     (one every 3 s from SUMO time 0 to 50 s; the scenario warms SUMO up for 20 s) -->
<routes>
    <vType id="ring" accel="2.6" decel="4.5" length="4.5" maxSpeed="8"/>
    <flow id="ring" type="ring" begin="0" end="50" period="3" departSpeed="max" departLane="best">
        <route edges="-105 102#3 102#0 102#1 104"/>
    </flow>
</routes>
