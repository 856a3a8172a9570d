<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="linear3" instantiationToken="{linear3-test-0001}"
  generationTool="cosim tests (hand-written C)" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="linear3" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="bar"><BaseUnit kg="1" m="-1" s="-2" factor="100000"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="u" valueReference="1" causality="input" start="0" unit="bar"/>
    <Float64 name="y" valueReference="2" causality="output" unit="bar"/>
    <Float64 name="k" valueReference="3" causality="parameter" variability="fixed" start="1"/>
    <Float64 name="b" valueReference="4" causality="parameter" variability="fixed" start="0" unit="bar"/>
    <Int32 name="n" valueReference="5" causality="output" variability="discrete"/>
    <Boolean name="positive" valueReference="6" causality="output" variability="discrete"/>
    <Float64 name="terminate_at" valueReference="7" causality="parameter" variability="fixed" start="-1"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2" dependencies="1" dependenciesKind="dependent"/>
    <Output valueReference="5" dependencies=""/>
    <Output valueReference="6" dependencies="1"/>
  </ModelStructure>
</fmiModelDescription>
