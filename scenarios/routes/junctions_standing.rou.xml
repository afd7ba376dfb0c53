<?xml version="1.0" encoding="UTF-8"?>
<!-- junctions map: a car standing in the ego's lane of Main Road (east) for 45 s from SUMO time 0, then driving off -->
<routes>
    <vType id="parked" length="4.5" maxSpeed="10"/>
    <vehicle id="standing" type="parked" depart="0" departPos="75" departSpeed="0" departLane="best">
        <route edges="100#1 100#2"/>
        <stop lane="100#1_1" endPos="80" duration="45"/>
    </vehicle>
</routes>
