<fmiModelDescription author="quadcosim developers" description="Desired trajectory X_d(t) with its first and second derivatives" fmiVersion="2.0" license="MIT" modelName="Trajectory" numberOfEventIndicators="0" variableNamingConvention="structured" version="0.1.0">
  <ModelExchange canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUstate="true" canNotUseMemoryManagementFunctions="true" canSerializeFMUstate="true" completedIntegratorStepNotNeeded="true" modelIdentifier="Trajectory" needsExecutionTool="false">
    <SourceFiles>
      <File name="runtime.c" />
      <File name="linalg.c" />
      <File name="fmi2.c" />
      <File name="trajectory.c" />
    </SourceFiles>
  </ModelExchange>
  <CoSimulation canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUstate="true" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" canNotUseMemoryManagementFunctions="true" canSerializeFMUstate="true" modelIdentifier="Trajectory" needsExecutionTool="false">
    <SourceFiles>
      <File name="runtime.c" />
      <File name="linalg.c" />
      <File name="fmi2.c" />
      <File name="trajectory.c" />
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="m">
      <BaseUnit m="1" />
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1" />
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2" />
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1" />
    </Unit>
    <Unit name="rad/s">
      <BaseUnit rad="1" s="-1" />
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category description="Log messages with fmi2Warning status." name="logStatusWarning" />
    <Category description="Log messages with fmi2Discard status." name="logStatusDiscard" />
    <Category description="Log messages with fmi2Error status." name="logStatusError" />
    <Category description="Log messages with fmi2Fatal status." name="logStatusFatal" />
    <Category description="Log all messages." name="logAll" />
  </LogCategories>
  <DefaultExperiment startTime="0.0" stepSize="0.001" stopTime="50.0" />
  <ModelVariables>
    <ScalarVariable causality="parameter" description="0: fixed point (px, py, pz); 1: circle of radius and omega about (cx, cy, cz), moving along z at climb (z points down)" name="mode" valueReference="0" variability="fixed">
      <Integer max="1" min="0" start="0" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Fixed point, x coordinate" name="px" valueReference="1" variability="tunable">
      <Real start="0" unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Fixed point, y coordinate" name="py" valueReference="2" variability="tunable">
      <Real start="0" unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Fixed point, z coordinate" name="pz" valueReference="3" variability="tunable">
      <Real start="0" unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Centre of the circle, x coordinate" name="cx" valueReference="4" variability="tunable">
      <Real start="0" unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Centre of the circle, y coordinate" name="cy" valueReference="5" variability="tunable">
      <Real start="0" unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Centre of the circle, z coordinate" name="cz" valueReference="6" variability="tunable">
      <Real start="0" unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Radius of the circle" name="radius" valueReference="7" variability="tunable">
      <Real start="1" unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Angular rate along the circle" name="omega" valueReference="8" variability="tunable">
      <Real start="1" unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Rate along z, positive downwards (non-zero: a spiral, Fig. 4)" name="climb" valueReference="9" variability="tunable">
      <Real start="0" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Desired yaw psi_d" name="yaw" valueReference="10" variability="tunable">
      <Real start="0" unit="rad" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Desired trajectory x" name="xd" valueReference="11" variability="continuous">
      <Real unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Desired trajectory y" name="yd" valueReference="12" variability="continuous">
      <Real unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Desired trajectory z" name="zd" valueReference="13" variability="continuous">
      <Real unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Desired trajectory vx" name="vxd" valueReference="14" variability="continuous">
      <Real unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Desired trajectory vy" name="vyd" valueReference="15" variability="continuous">
      <Real unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Desired trajectory vz" name="vzd" valueReference="16" variability="continuous">
      <Real unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Desired trajectory ax" name="axd" valueReference="17" variability="continuous">
      <Real unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Desired trajectory ay" name="ayd" valueReference="18" variability="continuous">
      <Real unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Desired trajectory az" name="azd" valueReference="19" variability="continuous">
      <Real unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Desired yaw psi_d" name="psid" valueReference="20" variability="continuous">
      <Real unit="rad" />
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown dependencies="" index="12" />
      <Unknown dependencies="" index="13" />
      <Unknown dependencies="" index="14" />
      <Unknown dependencies="" index="15" />
      <Unknown dependencies="" index="16" />
      <Unknown dependencies="" index="17" />
      <Unknown dependencies="" index="18" />
      <Unknown dependencies="" index="19" />
      <Unknown dependencies="" index="20" />
      <Unknown dependencies="" index="21" />
    </Outputs>
    <InitialUnknowns>
      <Unknown dependencies="1 2 3 4 5 6 7 8 9 10" index="12" />
      <Unknown dependencies="1 2 3 4 5 6 7 8 9 10" index="13" />
      <Unknown dependencies="1 2 3 4 5 6 7 8 9 10" index="14" />
      <Unknown dependencies="1 2 3 4 5 6 7 8 9 10" index="15" />
      <Unknown dependencies="1 2 3 4 5 6 7 8 9 10" index="16" />
      <Unknown dependencies="1 2 3 4 5 6 7 8 9 10" index="17" />
      <Unknown dependencies="1 2 3 4 5 6 7 8 9 10" index="18" />
      <Unknown dependencies="1 2 3 4 5 6 7 8 9 10" index="19" />
      <Unknown dependencies="1 2 3 4 5 6 7 8 9 10" index="20" />
      <Unknown dependencies="11" index="21" />
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
