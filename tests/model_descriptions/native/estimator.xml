<fmiModelDescription author="quadcosim developers" description="Kalman filter with force-augmented state, eqs. (17) and (19)-(23) of the report" fmiVersion="2.0" license="MIT" modelName="Estimator" variableNamingConvention="structured" version="0.1.0">
  <CoSimulation canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUstate="true" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" canNotUseMemoryManagementFunctions="true" canSerializeFMUstate="true" modelIdentifier="Estimator" needsExecutionTool="false">
    <SourceFiles>
      <File name="runtime.c" />
      <File name="linalg.c" />
      <File name="fmi2.c" />
      <File name="estimator.c" />
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="1">
      <BaseUnit />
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
    <Unit name="kg.m2">
      <BaseUnit kg="1" m="2" />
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
    <ScalarVariable causality="parameter" description="Vehicle mass m of the filter's model (must be &gt; 0)" name="m" valueReference="0" variability="fixed">
      <Real min="0" start="2" unit="kg" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Moment of inertia about the body x axis, filter's model (must be &gt; 0)" name="Ix" valueReference="1" variability="fixed">
      <Real min="0" start="0.5" unit="kg.m2" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Moment of inertia about the body y axis, filter's model (must be &gt; 0)" name="Iy" valueReference="2" variability="fixed">
      <Real min="0" start="0.5" unit="kg.m2" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Moment of inertia about the body z axis, filter's model (must be &gt; 0)" name="Iz" valueReference="3" variability="fixed">
      <Real min="0" start="0.9" unit="kg.m2" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Torque lag T1 of the filter's model, eq. (5) (must be &gt; 0)" name="T1" valueReference="4" variability="fixed">
      <Real min="0" start="0.001" unit="s" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Rate-loop time constant T2 of the filter's model, eq. (4) (must be &gt; 0)" name="T2" valueReference="5" variability="fixed">
      <Real min="0" start="0.001" unit="s" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Gravitational acceleration g of the filter's model (must be &gt; 0)" name="g" valueReference="6" variability="fixed">
      <Real min="0" start="9.81" unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Process noise covariance on each of the 15 vehicle states (must be &gt; 0)" name="W_state" valueReference="7" variability="fixed">
      <Real min="0" start="1000" unit="1" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Process noise covariance on each force state, eq. (17) (must be &gt; 0)" name="W_force" valueReference="8" variability="fixed">
      <Real min="0" start="1000" unit="1" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Measurement noise covariance on each position channel (must be &gt; 0)" name="V_position" valueReference="9" variability="fixed">
      <Real min="0" start="10" unit="1" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Measurement noise covariance on each attitude channel (must be &gt; 0)" name="V_attitude" valueReference="10" variability="fixed">
      <Real min="0" start="10" unit="1" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Commanded thrust deviation T" name="T" valueReference="11" variability="continuous">
      <Real start="0" unit="N" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Commanded roll rate" name="p_cmd" valueReference="12" variability="continuous">
      <Real start="0" unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Commanded pitch rate" name="q_cmd" valueReference="13" variability="continuous">
      <Real start="0" unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Commanded yaw rate" name="r_cmd" valueReference="14" variability="continuous">
      <Real start="0" unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Measured x" name="meas_x" valueReference="15" variability="continuous">
      <Real start="0" unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Measured y" name="meas_y" valueReference="16" variability="continuous">
      <Real start="0" unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Measured z" name="meas_z" valueReference="17" variability="continuous">
      <Real start="0" unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Measured phi" name="meas_phi" valueReference="18" variability="continuous">
      <Real start="0" unit="rad" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Measured theta" name="meas_theta" valueReference="19" variability="continuous">
      <Real start="0" unit="rad" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Measured psi" name="meas_psi" valueReference="20" variability="continuous">
      <Real start="0" unit="rad" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Estimate of the state x" name="x" valueReference="21" variability="continuous">
      <Real unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Estimate of the state y" name="y" valueReference="22" variability="continuous">
      <Real unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Estimate of the state z" name="z" valueReference="23" variability="continuous">
      <Real unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Estimate of the state vx" name="vx" valueReference="24" variability="continuous">
      <Real unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Estimate of the state vy" name="vy" valueReference="25" variability="continuous">
      <Real unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Estimate of the state vz" name="vz" valueReference="26" variability="continuous">
      <Real unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Estimate of the state phi" name="phi" valueReference="27" variability="continuous">
      <Real unit="rad" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Estimate of the state theta" name="theta" valueReference="28" variability="continuous">
      <Real unit="rad" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Estimate of the state psi" name="psi" valueReference="29" variability="continuous">
      <Real unit="rad" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Estimate of the state p" name="p" valueReference="30" variability="continuous">
      <Real unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Estimate of the state q" name="q" valueReference="31" variability="continuous">
      <Real unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Estimate of the state r" name="r" valueReference="32" variability="continuous">
      <Real unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Estimate of the state tau_phi" name="tau_phi" valueReference="33" variability="continuous">
      <Real unit="N.m" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Estimate of the state tau_theta" name="tau_theta" valueReference="34" variability="continuous">
      <Real unit="N.m" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Estimate of the state tau_psi" name="tau_psi" valueReference="35" variability="continuous">
      <Real unit="N.m" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Estimate of the external force Fx" name="Fx" valueReference="36" variability="continuous">
      <Real unit="N" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Estimate of the external force Fy" name="Fy" valueReference="37" variability="continuous">
      <Real unit="N" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Estimate of the external force Fz" name="Fz" valueReference="38" variability="continuous">
      <Real unit="N" />
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown dependencies="" index="22" />
      <Unknown dependencies="" index="23" />
      <Unknown dependencies="" index="24" />
      <Unknown dependencies="" index="25" />
      <Unknown dependencies="" index="26" />
      <Unknown dependencies="" index="27" />
      <Unknown dependencies="" index="28" />
      <Unknown dependencies="" index="29" />
      <Unknown dependencies="" index="30" />
      <Unknown dependencies="" index="31" />
      <Unknown dependencies="" index="32" />
      <Unknown dependencies="" index="33" />
      <Unknown dependencies="" index="34" />
      <Unknown dependencies="" index="35" />
      <Unknown dependencies="" index="36" />
      <Unknown dependencies="" index="37" />
      <Unknown dependencies="" index="38" />
      <Unknown dependencies="" index="39" />
    </Outputs>
    <InitialUnknowns>
      <Unknown dependencies="" index="22" />
      <Unknown dependencies="" index="23" />
      <Unknown dependencies="" index="24" />
      <Unknown dependencies="" index="25" />
      <Unknown dependencies="" index="26" />
      <Unknown dependencies="" index="27" />
      <Unknown dependencies="" index="28" />
      <Unknown dependencies="" index="29" />
      <Unknown dependencies="" index="30" />
      <Unknown dependencies="" index="31" />
      <Unknown dependencies="" index="32" />
      <Unknown dependencies="" index="33" />
      <Unknown dependencies="" index="34" />
      <Unknown dependencies="" index="35" />
      <Unknown dependencies="" index="36" />
      <Unknown dependencies="" index="37" />
      <Unknown dependencies="" index="38" />
      <Unknown dependencies="" index="39" />
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
