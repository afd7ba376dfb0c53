<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="dynamic_bicycle" instantiationToken="{a3f19d64-2c7b-4e85-b0d1-6e9c5a7f3b21}"
  description="Dynamic bicycle with linear tyre forces, blended to kinematic at low speed, with battery (gnc-cosim)"
  generationTool="gnc-cosim fmu/" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="dynamic_bicycle" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUState="true" canSerializeFMUState="true" canReturnEarlyAfterIntermediateUpdate="false"/>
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
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s" description="simulation time"/>
    <Float64 name="speed_request" valueReference="1" causality="input" variability="continuous" unit="m/s" start="0" description="requested longitudinal speed (clamped to [0, max_speed])"/>
    <Float64 name="steering_rate_request" valueReference="2" causality="input" variability="continuous" unit="rad/s" start="0" description="requested steering-angle rate"/>
    <Float64 name="friction" valueReference="3" causality="input" variability="continuous" start="0.7" description="road friction coefficient"/>
    <Float64 name="pos_x" valueReference="4" causality="output" variability="continuous" initial="calculated" unit="m" description="rear-axle x, world frame"/>
    <Float64 name="pos_y" valueReference="5" causality="output" variability="continuous" initial="calculated" unit="m" description="rear-axle y, world frame"/>
    <Float64 name="yaw" valueReference="6" causality="output" variability="continuous" initial="calculated" unit="rad" description="yaw angle, CCW from +x, wrapped to (-pi, pi]"/>
    <Float64 name="steer_angle" valueReference="7" causality="output" variability="continuous" initial="calculated" unit="rad" description="front-wheel steering angle"/>
    <Float64 name="speed" valueReference="8" causality="output" variability="continuous" initial="calculated" unit="m/s" description="longitudinal speed"/>
    <Float64 name="accel" valueReference="9" causality="output" variability="continuous" initial="calculated" unit="m/s2" description="mean longitudinal acceleration over the last communication step"/>
    <Float64 name="battery_energy" valueReference="10" causality="output" variability="continuous" initial="calculated" unit="J" description="energy left in the battery"/>
    <Float64 name="battery_power" valueReference="11" causality="output" variability="continuous" initial="calculated" unit="W" description="mean power drawn over the last communication step"/>
    <Float64 name="yaw_rate" valueReference="12" causality="output" variability="continuous" initial="calculated" unit="rad/s" description="yaw rate"/>
    <Float64 name="lateral_speed" valueReference="13" causality="output" variability="continuous" initial="calculated" unit="m/s" description="lateral speed of the centre of gravity (body frame)"/>
    <Float64 name="start_x" valueReference="14" causality="parameter" variability="fixed" initial="exact" unit="m" start="0" description="initial rear-axle x"/>
    <Float64 name="start_y" valueReference="15" causality="parameter" variability="fixed" initial="exact" unit="m" start="0" description="initial rear-axle y"/>
    <Float64 name="start_yaw" valueReference="16" causality="parameter" variability="fixed" initial="exact" unit="rad" start="0" description="initial yaw"/>
    <Float64 name="battery_capacity" valueReference="17" causality="parameter" variability="fixed" initial="exact" unit="J" start="2000000" description="initial battery energy"/>
    <Float64 name="wheelbase" valueReference="18" causality="parameter" variability="fixed" initial="exact" unit="m" start="2.7" description="wheelbase"/>
    <Float64 name="vehicle_mass" valueReference="19" causality="parameter" variability="fixed" initial="exact" unit="kg" start="1500" description="vehicle mass"/>
    <Float64 name="idle_power" valueReference="20" causality="parameter" variability="fixed" initial="exact" unit="W" start="1500" description="idle power drawn at all times"/>
    <Float64 name="max_accel" valueReference="21" causality="parameter" variability="fixed" initial="exact" unit="m/s2" start="2.5" description="maximum acceleration"/>
    <Float64 name="max_speed" valueReference="22" causality="parameter" variability="fixed" initial="exact" unit="m/s" start="13.88888888888889" description="maximum speed"/>
    <Float64 name="max_steer" valueReference="23" causality="parameter" variability="fixed" initial="exact" unit="rad" start="0.6" description="steering-angle limit"/>
    <Float64 name="max_steer_rate" valueReference="24" causality="parameter" variability="fixed" initial="exact" unit="rad/s" start="1" description="steering-rate limit"/>
    <Float64 name="gravity" valueReference="25" causality="parameter" variability="fixed" initial="exact" unit="m/s2" start="9.81" description="gravity"/>
    <Float64 name="start_speed" valueReference="26" causality="parameter" variability="fixed" initial="exact" unit="m/s" start="0" description="initial speed"/>
    <Float64 name="cg_to_rear" valueReference="27" causality="parameter" variability="fixed" initial="exact" unit="m" start="1.35" description="distance from the rear axle to the centre of gravity"/>
    <Float64 name="yaw_inertia" valueReference="28" causality="parameter" variability="fixed" initial="exact" unit="kg.m2" start="2500" description="yaw moment of inertia"/>
    <Float64 name="cornering_stiffness_front" valueReference="29" causality="parameter" variability="fixed" initial="exact" unit="N/rad" start="90000" description="front axle cornering stiffness"/>
    <Float64 name="cornering_stiffness_rear" valueReference="30" causality="parameter" variability="fixed" initial="exact" unit="N/rad" start="100000" description="rear axle cornering stiffness"/>
    <Float64 name="blend_speed_low" valueReference="31" causality="parameter" variability="fixed" initial="exact" unit="m/s" start="1" description="below this speed the model is purely kinematic"/>
    <Float64 name="blend_speed_high" valueReference="32" causality="parameter" variability="fixed" initial="exact" unit="m/s" start="3" description="above this speed the model is purely dynamic"/>
    <Float64 name="internal_step" valueReference="33" causality="parameter" variability="fixed" initial="exact" unit="s" start="0.002" description="internal integration step (RK4)"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="4"/>
    <Output valueReference="5"/>
    <Output valueReference="6"/>
    <Output valueReference="7"/>
    <Output valueReference="8"/>
    <Output valueReference="9"/>
    <Output valueReference="10"/>
    <Output valueReference="11"/>
    <Output valueReference="12"/>
    <Output valueReference="13"/>
    <InitialUnknown valueReference="4"/>
    <InitialUnknown valueReference="5"/>
    <InitialUnknown valueReference="6"/>
    <InitialUnknown valueReference="7"/>
    <InitialUnknown valueReference="8"/>
    <InitialUnknown valueReference="9"/>
    <InitialUnknown valueReference="10"/>
    <InitialUnknown valueReference="11"/>
    <InitialUnknown valueReference="12"/>
    <InitialUnknown valueReference="13"/>
  </ModelStructure>
</fmiModelDescription>
