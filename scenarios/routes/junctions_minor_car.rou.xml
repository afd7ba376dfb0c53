<?xml version="1.0" encoding="UTF-8"?>
<!-- junctions map: one car north on Side Street, timed to meet the ego at the priority junction with Main Road -->
<routes>
    <vType id="minor" accel="2.6" decel="4.5" length="4.5" maxSpeed="12"/>
    <vehicle id="minor" type="minor" depart="0" departPos="30" departSpeed="8" departLane="best">
        <route edges="101#0 101#1"/>
    </vehicle>
</routes>
