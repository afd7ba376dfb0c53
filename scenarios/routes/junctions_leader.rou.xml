<?xml version="1.0" encoding="UTF-8"?>
<!-- junctions map: a leader east along Main Road ahead of the ego that brakes hard (decel 7.5 m/s2, SUMO plans
     its stop with it) for a 15 s stop on its lane, then drives on -->
<routes>
    <vType id="hard_braker" accel="2.0" decel="7.5" emergencyDecel="9" length="4.5" maxSpeed="5.5"/>
    <vehicle id="leader" type="hard_braker" depart="0" departPos="45" departSpeed="5" departLane="best">
        <route edges="100#0 100#1 100#2"/>
        <stop lane="100#1_1" endPos="60" duration="15"/>
    </vehicle>
</routes>
