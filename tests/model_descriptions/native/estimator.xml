<fmiModelDescription author="quadcosim developers" description="Kalman filter with force-augmented state, eqs. (17) and (19)-(23) of the report" fmiVersion="2.0" license="MIT" modelName="Estimator" numberOfEventIndicators="0" variableNamingConvention="structured" version="0.1.0">
  <ModelExchange canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUstate="true" canNotUseMemoryManagementFunctions="true" canSerializeFMUstate="true" completedIntegratorStepNotNeeded="true" modelIdentifier="Estimator" needsExecutionTool="false" providesDirectionalDerivative="true">
    <SourceFiles>
      <File name="runtime.c" />
      <File name="linalg.c" />
      <File name="fmi2.c" />
      <File name="estimator.c" />
    </SourceFiles>
  </ModelExchange>
  <CoSimulation canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUstate="true" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" canNotUseMemoryManagementFunctions="true" canSerializeFMUstate="true" modelIdentifier="Estimator" needsExecutionTool="false" providesDirectionalDerivative="true">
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
    <Unit name="N.m/s">
      <BaseUnit kg="1" m="2" s="-3" />
    </Unit>
    <Unit name="N/s">
      <BaseUnit kg="1" m="1" s="-3" />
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
    <Unit name="rad/s2">
      <BaseUnit rad="1" s="-2" />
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
    <ScalarVariable causality="local" description="Continuous state 0, which holds the value of output x" name="state.x" valueReference="39" variability="continuous">
      <Real unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 1, which holds the value of output y" name="state.y" valueReference="40" variability="continuous">
      <Real unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 2, which holds the value of output z" name="state.z" valueReference="41" variability="continuous">
      <Real unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 3, which holds the value of output vx" name="state.vx" valueReference="42" variability="continuous">
      <Real unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 4, which holds the value of output vy" name="state.vy" valueReference="43" variability="continuous">
      <Real unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 5, which holds the value of output vz" name="state.vz" valueReference="44" variability="continuous">
      <Real unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 6, which holds the value of output phi" name="state.phi" valueReference="45" variability="continuous">
      <Real unit="rad" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 7, which holds the value of output theta" name="state.theta" valueReference="46" variability="continuous">
      <Real unit="rad" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 8, which holds the value of output psi" name="state.psi" valueReference="47" variability="continuous">
      <Real unit="rad" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 9, which holds the value of output p" name="state.p" valueReference="48" variability="continuous">
      <Real unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 10, which holds the value of output q" name="state.q" valueReference="49" variability="continuous">
      <Real unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 11, which holds the value of output r" name="state.r" valueReference="50" variability="continuous">
      <Real unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 12, which holds the value of output tau_phi" name="state.tau_phi" valueReference="51" variability="continuous">
      <Real unit="N.m" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 13, which holds the value of output tau_theta" name="state.tau_theta" valueReference="52" variability="continuous">
      <Real unit="N.m" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 14, which holds the value of output tau_psi" name="state.tau_psi" valueReference="53" variability="continuous">
      <Real unit="N.m" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 15, which holds the value of output Fx" name="state.Fx" valueReference="54" variability="continuous">
      <Real unit="N" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 16, which holds the value of output Fy" name="state.Fy" valueReference="55" variability="continuous">
      <Real unit="N" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 17, which holds the value of output Fz" name="state.Fz" valueReference="56" variability="continuous">
      <Real unit="N" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.x" name="der(state.x)" valueReference="57" variability="continuous">
      <Real derivative="40" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.y" name="der(state.y)" valueReference="58" variability="continuous">
      <Real derivative="41" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.z" name="der(state.z)" valueReference="59" variability="continuous">
      <Real derivative="42" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.vx" name="der(state.vx)" valueReference="60" variability="continuous">
      <Real derivative="43" unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.vy" name="der(state.vy)" valueReference="61" variability="continuous">
      <Real derivative="44" unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.vz" name="der(state.vz)" valueReference="62" variability="continuous">
      <Real derivative="45" unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.phi" name="der(state.phi)" valueReference="63" variability="continuous">
      <Real derivative="46" unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.theta" name="der(state.theta)" valueReference="64" variability="continuous">
      <Real derivative="47" unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.psi" name="der(state.psi)" valueReference="65" variability="continuous">
      <Real derivative="48" unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.p" name="der(state.p)" valueReference="66" variability="continuous">
      <Real derivative="49" unit="rad/s2" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.q" name="der(state.q)" valueReference="67" variability="continuous">
      <Real derivative="50" unit="rad/s2" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.r" name="der(state.r)" valueReference="68" variability="continuous">
      <Real derivative="51" unit="rad/s2" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.tau_phi" name="der(state.tau_phi)" valueReference="69" variability="continuous">
      <Real derivative="52" unit="N.m/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.tau_theta" name="der(state.tau_theta)" valueReference="70" variability="continuous">
      <Real derivative="53" unit="N.m/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.tau_psi" name="der(state.tau_psi)" valueReference="71" variability="continuous">
      <Real derivative="54" unit="N.m/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.Fx" name="der(state.Fx)" valueReference="72" variability="continuous">
      <Real derivative="55" unit="N/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.Fy" name="der(state.Fy)" valueReference="73" variability="continuous">
      <Real derivative="56" unit="N/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.Fz" name="der(state.Fz)" valueReference="74" variability="continuous">
      <Real derivative="57" unit="N/s" />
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
    <Derivatives>
      <Unknown index="58" />
      <Unknown index="59" />
      <Unknown index="60" />
      <Unknown index="61" />
      <Unknown index="62" />
      <Unknown index="63" />
      <Unknown index="64" />
      <Unknown index="65" />
      <Unknown index="66" />
      <Unknown index="67" />
      <Unknown index="68" />
      <Unknown index="69" />
      <Unknown index="70" />
      <Unknown index="71" />
      <Unknown index="72" />
      <Unknown index="73" />
      <Unknown index="74" />
      <Unknown index="75" />
    </Derivatives>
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
      <Unknown dependencies="" index="40" />
      <Unknown dependencies="" index="41" />
      <Unknown dependencies="" index="42" />
      <Unknown dependencies="" index="43" />
      <Unknown dependencies="" index="44" />
      <Unknown dependencies="" index="45" />
      <Unknown dependencies="" index="46" />
      <Unknown dependencies="" index="47" />
      <Unknown dependencies="" index="48" />
      <Unknown dependencies="" index="49" />
      <Unknown dependencies="" index="50" />
      <Unknown dependencies="" index="51" />
      <Unknown dependencies="" index="52" />
      <Unknown dependencies="" index="53" />
      <Unknown dependencies="" index="54" />
      <Unknown dependencies="" index="55" />
      <Unknown dependencies="" index="56" />
      <Unknown dependencies="" index="57" />
      <Unknown index="58" />
      <Unknown index="59" />
      <Unknown index="60" />
      <Unknown index="61" />
      <Unknown index="62" />
      <Unknown index="63" />
      <Unknown index="64" />
      <Unknown index="65" />
      <Unknown index="66" />
      <Unknown index="67" />
      <Unknown index="68" />
      <Unknown index="69" />
      <Unknown index="70" />
      <Unknown index="71" />
      <Unknown index="72" />
      <Unknown index="73" />
      <Unknown index="74" />
      <Unknown index="75" />
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
