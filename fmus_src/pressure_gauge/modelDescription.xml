<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="pressure_gauge" instantiationToken="{pressure-gauge-fmi3-0001}"
  description="Quartz depth gauge (supplier model, FMI 3.0): reading in bar"
  generationTool="hand-written C (cosim examples)" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="pressure_gauge" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUState="true" canSerializeFMUState="true"/>
  <UnitDefinitions>
    <Unit name="bar"><BaseUnit kg="1" m="-1" s="-2" factor="100000"/></Unit>
    <Unit name="1"><BaseUnit/></Unit>
  </UnitDefinitions>
  <DefaultExperiment stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="ambient_pressure" valueReference="1" causality="input" start="1.01325" unit="bar" min="0"/>
    <Float64 name="reading" valueReference="2" causality="output" unit="bar" min="0"/>
    <Float64 name="full_scale" valueReference="3" causality="parameter" variability="fixed" start="700" unit="bar" min="0"/>
    <Float64 name="accuracy" valueReference="4" causality="parameter" variability="fixed" start="0.0001" unit="1" min="0"/>
    <Float64 name="noise" valueReference="5" causality="parameter" variability="fixed" start="0.00014" unit="bar" min="0"/>
    <Float64 name="resolution" valueReference="6" causality="parameter" variability="fixed" start="7e-06" unit="bar" min="0"/>
    <Int32 name="seed" valueReference="7" causality="parameter" variability="fixed" start="0"/>
    <Boolean name="in_range" valueReference="8" causality="output" variability="discrete" description="the ambient pressure is within the rated full scale"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2" dependencies=""/>
    <Output valueReference="8" dependencies=""/>
    <InitialUnknown valueReference="2"/>
    <InitialUnknown valueReference="8"/>
  </ModelStructure>
</fmiModelDescription>
