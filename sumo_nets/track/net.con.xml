<connections>
    <crossing node="r2_split" edges="r2baaa -r2baaa" priority="true" width="4.00"/>
</connections>
