<?xml version="1.0" encoding="utf-8"?>
<!-- The supplier's thruster bank, declared with the OSP-IS groups of cosim's thrusters slot: a
     group of the same name pairs the slot's variables with these by position, so
     cosim validate - -replace thrusters=supplier_thrusters.fmu needs no - -map. -->
<OspModelDescription xmlns="https://open-simulation-platform.com/OspModelDescription/1.0.1" version="1.0">
  <VariableGroups>
    <Generic name="thrust_sp"><Variable ref="Thruster1.ForceDemand" unit="kgf"/><Variable ref="Thruster2.ForceDemand" unit="kgf"/><Variable ref="Thruster3.ForceDemand" unit="kgf"/><Variable ref="Thruster4.ForceDemand" unit="kgf"/><Variable ref="Thruster5.ForceDemand" unit="kgf"/><Variable ref="Thruster6.ForceDemand" unit="kgf"/><Variable ref="Thruster7.ForceDemand" unit="kgf"/><Variable ref="Thruster8.ForceDemand" unit="kgf"/></Generic>
    <Generic name="thrust"><Variable ref="Thruster1.Force" unit="kgf"/><Variable ref="Thruster2.Force" unit="kgf"/><Variable ref="Thruster3.Force" unit="kgf"/><Variable ref="Thruster4.Force" unit="kgf"/><Variable ref="Thruster5.Force" unit="kgf"/><Variable ref="Thruster6.Force" unit="kgf"/><Variable ref="Thruster7.Force" unit="kgf"/><Variable ref="Thruster8.Force" unit="kgf"/></Generic>
    <Generic name="rho"><Variable ref="WaterDensity" unit="g/cm3"/></Generic>
  </VariableGroups>
</OspModelDescription>
