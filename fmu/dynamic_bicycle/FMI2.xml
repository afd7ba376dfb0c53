<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="dynamic_bicycle" guid="{a3f19d64-2c7b-4e85-b0d1-6e9c5a7f3b21}"
  description="Dynamic bicycle with linear tyre forces, blended to kinematic at low speed, with battery (gnc-cosim)"
  generationTool="gnc-cosim fmu/" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="dynamic_bicycle" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true">
    <SourceFiles>
      <File name="model.c"/>
      <File name="fmi2.c"/>
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="J"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N/rad"><BaseUnit kg="1" m="1" s="-2" rad="-1"/></Unit>
    <Unit name="W"><BaseUnit kg="1" m="2" s="-3"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="events such as the battery running empty"/>
    <Category name="logStatusWarning" description="warnings"/>
    <Category name="logStatusError" description="errors"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="speed_request" valueReference="1" causality="input" variability="continuous" description="requested longitudinal speed (clamped to [0, max_speed])">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="steering_rate_request" valueReference="2" causality="input" variability="continuous" description="requested steering-angle rate">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="friction" valueReference="3" causality="input" variability="continuous" description="road friction coefficient">
      <Real start="0.7"/>
    </ScalarVariable>
    <ScalarVariable name="pos_x" valueReference="4" causality="output" variability="continuous" initial="calculated" description="rear-axle x, world frame">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="pos_y" valueReference="5" causality="output" variability="continuous" initial="calculated" description="rear-axle y, world frame">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="yaw" valueReference="6" causality="output" variability="continuous" initial="calculated" description="yaw angle, CCW from +x, wrapped to (-pi, pi]">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="steer_angle" valueReference="7" causality="output" variability="continuous" initial="calculated" description="front-wheel steering angle">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="speed" valueReference="8" causality="output" variability="continuous" initial="calculated" description="longitudinal speed">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="accel" valueReference="9" causality="output" variability="continuous" initial="calculated" description="mean longitudinal acceleration over the last communication step">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <ScalarVariable name="battery_energy" valueReference="10" causality="output" variability="continuous" initial="calculated" description="energy left in the battery">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="battery_power" valueReference="11" causality="output" variability="continuous" initial="calculated" description="mean power drawn over the last communication step">
      <Real unit="W"/>
    </ScalarVariable>
    <ScalarVariable name="yaw_rate" valueReference="12" causality="output" variability="continuous" initial="calculated" description="yaw rate">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="lateral_speed" valueReference="13" causality="output" variability="continuous" initial="calculated" description="lateral speed of the centre of gravity (body frame)">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="start_x" valueReference="14" causality="parameter" variability="fixed" initial="exact" description="initial rear-axle x">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="start_y" valueReference="15" causality="parameter" variability="fixed" initial="exact" description="initial rear-axle y">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="start_yaw" valueReference="16" causality="parameter" variability="fixed" initial="exact" description="initial yaw">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="battery_capacity" valueReference="17" causality="parameter" variability="fixed" initial="exact" description="initial battery energy">
      <Real unit="J" start="2000000"/>
    </ScalarVariable>
    <ScalarVariable name="wheelbase" valueReference="18" causality="parameter" variability="fixed" initial="exact" description="wheelbase">
      <Real unit="m" start="2.7"/>
    </ScalarVariable>
    <ScalarVariable name="vehicle_mass" valueReference="19" causality="parameter" variability="fixed" initial="exact" description="vehicle mass">
      <Real unit="kg" start="1500"/>
    </ScalarVariable>
    <ScalarVariable name="idle_power" valueReference="20" causality="parameter" variability="fixed" initial="exact" description="idle power drawn at all times">
      <Real unit="W" start="1500"/>
    </ScalarVariable>
    <ScalarVariable name="max_accel" valueReference="21" causality="parameter" variability="fixed" initial="exact" description="maximum acceleration">
      <Real unit="m/s2" start="2.5"/>
    </ScalarVariable>
    <ScalarVariable name="max_speed" valueReference="22" causality="parameter" variability="fixed" initial="exact" description="maximum speed">
      <Real unit="m/s" start="13.88888888888889"/>
    </ScalarVariable>
    <ScalarVariable name="max_steer" valueReference="23" causality="parameter" variability="fixed" initial="exact" description="steering-angle limit">
      <Real unit="rad" start="0.6"/>
    </ScalarVariable>
    <ScalarVariable name="max_steer_rate" valueReference="24" causality="parameter" variability="fixed" initial="exact" description="steering-rate limit">
      <Real unit="rad/s" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="gravity" valueReference="25" causality="parameter" variability="fixed" initial="exact" description="gravity">
      <Real unit="m/s2" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="start_speed" valueReference="26" causality="parameter" variability="fixed" initial="exact" description="initial speed">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="cg_to_rear" valueReference="27" causality="parameter" variability="fixed" initial="exact" description="distance from the rear axle to the centre of gravity">
      <Real unit="m" start="1.35"/>
    </ScalarVariable>
    <ScalarVariable name="yaw_inertia" valueReference="28" causality="parameter" variability="fixed" initial="exact" description="yaw moment of inertia">
      <Real unit="kg.m2" start="2500"/>
    </ScalarVariable>
    <ScalarVariable name="cornering_stiffness_front" valueReference="29" causality="parameter" variability="fixed" initial="exact" description="front axle cornering stiffness">
      <Real unit="N/rad" start="90000"/>
    </ScalarVariable>
    <ScalarVariable name="cornering_stiffness_rear" valueReference="30" causality="parameter" variability="fixed" initial="exact" description="rear axle cornering stiffness">
      <Real unit="N/rad" start="100000"/>
    </ScalarVariable>
    <ScalarVariable name="blend_speed_low" valueReference="31" causality="parameter" variability="fixed" initial="exact" description="below this speed the model is purely kinematic">
      <Real unit="m/s" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="blend_speed_high" valueReference="32" causality="parameter" variability="fixed" initial="exact" description="above this speed the model is purely dynamic">
      <Real unit="m/s" start="3"/>
    </ScalarVariable>
    <ScalarVariable name="internal_step" valueReference="33" causality="parameter" variability="fixed" initial="exact" description="internal integration step (RK4)">
      <Real unit="s" start="0.002"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="4"/>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
      <Unknown index="12"/>
      <Unknown index="13"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="4"/>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
      <Unknown index="12"/>
      <Unknown index="13"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
