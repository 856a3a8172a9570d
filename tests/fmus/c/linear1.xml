<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="1.0" modelName="linear1" modelIdentifier="linear1"
  guid="{linear1-test-0001}" generationTool="cosim tests (hand-written C)" numberOfContinuousStates="0"
  numberOfEventIndicators="0" variableNamingConvention="structured">
  <DefaultExperiment startTime="0" stopTime="1" tolerance="1e-6"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous"><Real/></ScalarVariable>
    <ScalarVariable name="k" valueReference="2" causality="input" variability="parameter"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="b" valueReference="3" causality="input" variability="parameter"><Real start="0"/></ScalarVariable>
  </ModelVariables>
  <Implementation>
    <CoSimulation_StandAlone><Capabilities canHandleVariableCommunicationStepSize="true"/></CoSimulation_StandAlone>
  </Implementation>
</fmiModelDescription>
