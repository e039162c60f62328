<fmiModelDescription author="quadcosim developers" description="Position and attitude controller, eqs. (9), (10), (13) and (14) of the report" fmiVersion="2.0" license="MIT" modelName="Controller" numberOfEventIndicators="0" variableNamingConvention="structured" version="0.1.0">
  <ModelExchange canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUstate="true" canNotUseMemoryManagementFunctions="true" canSerializeFMUstate="true" completedIntegratorStepNotNeeded="true" modelIdentifier="Controller" needsExecutionTool="false" providesDirectionalDerivative="true">
    <SourceFiles>
      <File name="runtime.c" />
      <File name="linalg.c" />
      <File name="fmi2.c" />
      <File name="controller.c" />
    </SourceFiles>
  </ModelExchange>
  <CoSimulation canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUstate="true" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" canNotUseMemoryManagementFunctions="true" canSerializeFMUstate="true" modelIdentifier="Controller" needsExecutionTool="false" providesDirectionalDerivative="true">
    <SourceFiles>
      <File name="runtime.c" />
      <File name="linalg.c" />
      <File name="fmi2.c" />
      <File name="controller.c" />
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="1/s">
      <BaseUnit s="-1" />
    </Unit>
    <Unit name="1/s2">
      <BaseUnit s="-2" />
    </Unit>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2" />
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2" />
    </Unit>
    <Unit name="kg">
      <BaseUnit kg="1" />
    </Unit>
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
  <DefaultExperiment startTime="0.0" stepSize="0.001" stopTime="20.0" />
  <ModelVariables>
    <ScalarVariable causality="parameter" description="Position gain on x, eq. (13)" name="kxp" valueReference="0" variability="tunable">
      <Real start="20" unit="1/s2" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Position gain on y" name="kyp" valueReference="1" variability="tunable">
      <Real start="20" unit="1/s2" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Position gain on z, eq. (9)" name="kzp" valueReference="2" variability="tunable">
      <Real start="20" unit="1/s2" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Velocity gain on x, eq. (13)" name="kxd" valueReference="3" variability="tunable">
      <Real start="10" unit="1/s" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Velocity gain on y" name="kyd" valueReference="4" variability="tunable">
      <Real start="10" unit="1/s" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Velocity gain on z, eq. (9)" name="kzd" valueReference="5" variability="tunable">
      <Real start="10" unit="1/s" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Roll gain" name="kphi" valueReference="6" variability="tunable">
      <Real start="20" unit="1/s" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Pitch gain, eq. (14)" name="ktheta" valueReference="7" variability="tunable">
      <Real start="20" unit="1/s" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Yaw gain, eq. (10)" name="kpsi" valueReference="8" variability="tunable">
      <Real start="1" unit="1/s" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Vehicle mass m used by eq. (9) (must be &gt; 0)" name="m" valueReference="9" variability="tunable">
      <Real min="0" start="2" unit="kg" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Gravitational acceleration g used by eq. (13) (must be &gt; 0)" name="g" valueReference="10" variability="tunable">
      <Real min="0" start="9.81" unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Add the feed-forward terms of eqs. (9), (13), (14) as printed (off in the authors' code)" name="acc_feedforward" valueReference="11" variability="fixed">
      <Boolean start="false" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Feed the reference's rate into the velocity errors, eqs. (9) and (13) as printed (on for the controller tested alone, Fig. 4); off: eq. (24) with X_r alone, the vehicle's own velocity damped, as the authors ran Figs. 6-8" name="reference_rate" valueReference="12" variability="fixed">
      <Boolean start="false" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Estimated state x" name="x" valueReference="13" variability="continuous">
      <Real start="0" unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Estimated state y" name="y" valueReference="14" variability="continuous">
      <Real start="0" unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Estimated state z" name="z" valueReference="15" variability="continuous">
      <Real start="0" unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Estimated state vx" name="vx" valueReference="16" variability="continuous">
      <Real start="0" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Estimated state vy" name="vy" valueReference="17" variability="continuous">
      <Real start="0" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Estimated state vz" name="vz" valueReference="18" variability="continuous">
      <Real start="0" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Estimated state phi" name="phi" valueReference="19" variability="continuous">
      <Real start="0" unit="rad" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Estimated state theta" name="theta" valueReference="20" variability="continuous">
      <Real start="0" unit="rad" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Estimated state psi" name="psi" valueReference="21" variability="continuous">
      <Real start="0" unit="rad" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Estimated state p" name="p" valueReference="22" variability="continuous">
      <Real start="0" unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Estimated state q" name="q" valueReference="23" variability="continuous">
      <Real start="0" unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Estimated state r" name="r" valueReference="24" variability="continuous">
      <Real start="0" unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Estimated state tau_phi" name="tau_phi" valueReference="25" variability="continuous">
      <Real start="0" unit="N.m" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Estimated state tau_theta" name="tau_theta" valueReference="26" variability="continuous">
      <Real start="0" unit="N.m" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Estimated state tau_psi" name="tau_psi" valueReference="27" variability="continuous">
      <Real start="0" unit="N.m" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Modified reference x" name="xr" valueReference="28" variability="continuous">
      <Real start="0" unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Modified reference y" name="yr" valueReference="29" variability="continuous">
      <Real start="0" unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Modified reference z" name="zr" valueReference="30" variability="continuous">
      <Real start="0" unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Modified reference vx" name="vxr" valueReference="31" variability="continuous">
      <Real start="0" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Modified reference vy" name="vyr" valueReference="32" variability="continuous">
      <Real start="0" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Modified reference vz" name="vzr" valueReference="33" variability="continuous">
      <Real start="0" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Modified reference ax" name="axr" valueReference="34" variability="continuous">
      <Real start="0" unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Modified reference ay" name="ayr" valueReference="35" variability="continuous">
      <Real start="0" unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Modified reference az" name="azr" valueReference="36" variability="continuous">
      <Real start="0" unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Yaw reference psi_r" name="psir" valueReference="37" variability="continuous">
      <Real start="0" unit="rad" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Thrust deviation T, eq. (9)" name="T" valueReference="38" variability="continuous">
      <Real unit="N" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Roll rate command p_cmd" name="p_cmd" valueReference="39" variability="continuous">
      <Real unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Pitch rate command q_cmd, eq. (14)" name="q_cmd" valueReference="40" variability="continuous">
      <Real unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Yaw rate command r_cmd, eq. (10)" name="r_cmd" valueReference="41" variability="continuous">
      <Real unit="rad/s" />
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown dependencies="16 19 31 34 37" index="39" />
      <Unknown dependencies="15 18 20 30 33 36" index="40" />
      <Unknown dependencies="14 17 21 29 32 35" index="41" />
      <Unknown dependencies="22 38" index="42" />
    </Outputs>
    <InitialUnknowns>
      <Unknown dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 16 19 31 34 37" index="39" />
      <Unknown dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 15 18 20 30 33 36" index="40" />
      <Unknown dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 17 21 29 32 35" index="41" />
      <Unknown dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 22 38" index="42" />
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
