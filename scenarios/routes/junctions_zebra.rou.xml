<?xml version="1.0" encoding="UTF-8"?>
<!-- junctions map: a person walks along the south sidewalk of Main Road and steps onto the zebra crossing
     at x = 100 m as the ego comes east, to the north side -->
<routes>
    <person id="walker" depart="3" departPos="85">
        <walk from="100#0" to="-100#0" arrivalPos="3"/>
    </person>
</routes>
