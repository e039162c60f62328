<fmiModelDescription author="quadcosim developers" description="The human's push: a constant force over a time window" fmiVersion="2.0" license="MIT" modelName="Human" numberOfEventIndicators="0" variableNamingConvention="structured" version="0.1.0">
  <ModelExchange canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUstate="true" canNotUseMemoryManagementFunctions="true" canSerializeFMUstate="true" completedIntegratorStepNotNeeded="true" modelIdentifier="Human" needsExecutionTool="false">
    <SourceFiles>
      <File name="runtime.c" />
      <File name="linalg.c" />
      <File name="fmi2.c" />
      <File name="human.c" />
    </SourceFiles>
  </ModelExchange>
  <CoSimulation canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUstate="true" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" canNotUseMemoryManagementFunctions="true" canSerializeFMUstate="true" modelIdentifier="Human" needsExecutionTool="false">
    <SourceFiles>
      <File name="runtime.c" />
      <File name="linalg.c" />
      <File name="fmi2.c" />
      <File name="human.c" />
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2" />
    </Unit>
    <Unit name="s">
      <BaseUnit s="1" />
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category description="Log messages with fmi2Warning status." name="logStatusWarning" />
    <Category description="Log messages with fmi2Discard status." name="logStatusDiscard" />
    <Category description="Log messages with fmi2Error status." name="logStatusError" />
    <Category description="Log messages with fmi2Fatal status." name="logStatusFatal" />
    <Category description="Log all messages." name="logAll" />
  </LogCategories>
  <DefaultExperiment startTime="0.0" stepSize="0.001" stopTime="20.0" />
  <ModelVariables>
    <ScalarVariable causality="parameter" description="Push along x while it lasts" name="amplitude_x" valueReference="0" variability="tunable">
      <Real start="0" unit="N" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Push along y while it lasts" name="amplitude_y" valueReference="1" variability="tunable">
      <Real start="0" unit="N" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Push along z while it lasts" name="amplitude_z" valueReference="2" variability="tunable">
      <Real start="0" unit="N" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Time the push starts (inclusive)" name="t_start" valueReference="3" variability="tunable">
      <Real start="0" unit="s" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Time the push ends (exclusive)" name="t_end" valueReference="4" variability="tunable">
      <Real start="0" unit="s" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Push along x" name="Fx" valueReference="5" variability="continuous">
      <Real unit="N" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Push along y" name="Fy" valueReference="6" variability="continuous">
      <Real unit="N" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Push along z" name="Fz" valueReference="7" variability="continuous">
      <Real unit="N" />
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown dependencies="" index="6" />
      <Unknown dependencies="" index="7" />
      <Unknown dependencies="" index="8" />
    </Outputs>
    <InitialUnknowns>
      <Unknown dependencies="1 2 3 4 5" index="6" />
      <Unknown dependencies="1 2 3 4 5" index="7" />
      <Unknown dependencies="1 2 3 4 5" index="8" />
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
