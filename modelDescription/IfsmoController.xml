<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="IfsmoController" guid="{25ea1ebe-fc2d-51de-3522-f0599fecec21}" description="Sensorless SPMSM drive controller: improved full-order sliding-mode observer (Xu et al., IEEE Access 9, 2021), normalised gain-scheduled PLL, PI current and speed control, SVPWM" author="ifsmo-fmu developers" version="0.1.0" license="MIT" generationTool="ifsmo-fmu 0.1.0" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="IfsmoController" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="A">
      <BaseUnit A="1"/>
    </Unit>
    <Unit name="V">
      <BaseUnit kg="1" m="2" s="-3" A="-1"/>
    </Unit>
    <Unit name="Ohm">
      <BaseUnit kg="1" m="2" s="-3" A="-2"/>
    </Unit>
    <Unit name="H">
      <BaseUnit kg="1" m="2" s="-2" A="-2"/>
      <DisplayUnit name="mH" factor="1000.0"/>
    </Unit>
    <Unit name="Wb">
      <BaseUnit kg="1" m="2" s="-2" A="-1"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
      <DisplayUnit name="deg" factor="57.29577951308232"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
      <DisplayUnit name="rpm" factor="9.54929658551372"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
      <DisplayUnit name="us" factor="1000000.0"/>
    </Unit>
    <Unit name="kg.m2">
      <BaseUnit kg="1" m="2"/>
    </Unit>
    <Unit name="V/A">
      <BaseUnit kg="1" m="2" s="-3" A="-2"/>
    </Unit>
    <Unit name="V/(A.s)">
      <BaseUnit kg="1" m="2" s="-4" A="-2"/>
    </Unit>
    <Unit name="A.s/rad">
      <BaseUnit s="1" A="1" rad="-1"/>
    </Unit>
    <Unit name="A/rad">
      <BaseUnit A="1" rad="-1"/>
    </Unit>
    <Unit name="A.s2/rad">
      <BaseUnit s="2" A="1" rad="-1"/>
    </Unit>
    <Unit name="rad/s2">
      <BaseUnit s="-2" rad="1"/>
    </Unit>
    <Unit name="1">
      <BaseUnit/>
    </Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <SimpleType name="StartupPhase" description="phase of the start-up sequence">
      <Enumeration>
        <Item name="stopped" value="0" description="disabled, waiting for a speed reference or measuring the current sensors&apos; offsets: gates off"/>
        <Item name="align" value="1" description="d-axis alignment"/>
        <Item name="open_loop" value="2" description="open-loop I/f ramp"/>
        <Item name="handover" value="3" description="blend to closed loop"/>
        <Item name="closed_loop" value="4" description="sensorless closed loop"/>
        <Item name="fault" value="5" description="stopped after loss of lock, stall, pull-out, failed start or failed identification: the safe state (startup.safe_state) until enable = false"/>
        <Item name="identify" value="6" description="self-commissioning at standstill and in its own I/f spin (startup.mode = identify)"/>
        <Item name="catch" value="7" description="flying start: gates off and short zero-vector pulses find the speed, direction and angle of a rotor that may still turn; then closed loop at that speed, the low-speed I/f, or the start from rest"/>
        <Item name="coast" value="8" description="the rotor turns faster than the DC link can hold (current flows through the diodes with the gates off): the safe state until it has slowed down, then the catch again"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="IdStage" description="stage of the self-commissioning (startup.mode = identify)">
      <Enumeration>
        <Item name="off" value="0" description="not identifying, or waiting for a non-zero speed_ref"/>
        <Item name="pulse" value="1" description="one-sample voltage pulses: does current flow, apparent inductance"/>
        <Item name="level1" value="2" description="DC current 0.2*i_rated at standstill"/>
        <Item name="level2" value="3" description="DC current 0.4*i_rated at standstill: R_s from the two levels"/>
        <Item name="inject_d" value="4" description="square-wave voltage on the d axis: L_d"/>
        <Item name="inject_q" value="5" description="square-wave voltage on the q axis: L_q"/>
        <Item name="align" value="6" description="rotor aligned by a damped current vector"/>
        <Item name="spin" value="7" description="I/f spin to 0.2*n_rated: first flux estimate from the EMF"/>
        <Item name="handover" value="8" description="start-up sequencer&apos;s convergence check and handover, tuned from the values so far"/>
        <Item name="psi" value="9" description="sensorless closed loop at 0.2*n_rated: flux from the observer&apos;s EMF"/>
        <Item name="inertia_up" value="10" description="acceleration with a constant q current"/>
        <Item name="inertia_down" value="11" description="deceleration with the opposite q current: J"/>
        <Item name="done" value="12" description="identified values applied, auto tuning re-run, running to speed_ref"/>
        <Item name="failed" value="13" description="a measurement was not possible (the log says why): zero voltage until enable = false"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="TuningMode" description="where the gains come from">
      <Enumeration>
        <Item name="manual" value="1" description="the gains as set in observer.*, pll.*, current_ctrl.*, speed_ctrl.* and startup.*"/>
        <Item name="auto" value="2" description="every gain derived from the motor data (motor.*), control.Ts and the tuning.* bandwidths; the values in use are the tuned.* outputs"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="ObserverKind" description="back-EMF observer">
      <Enumeration>
        <Item name="IFSMO" value="1" description="improved full-order sliding-mode observer (the paper&apos;s)"/>
        <Item name="FSMO" value="2" description="conventional full-order SMO with fixed-gain PLL (the paper&apos;s baseline)"/>
        <Item name="SMO_LPF" value="3" description="SMO + speed-tracking low-pass filter + atan2 (Kim 2011 / AN1078)"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="FsmoSwitch" description="FSMO switching function">
      <Enumeration>
        <Item name="saturation" value="1" description="sat(i_err/Delta)"/>
        <Item name="sign" value="2" description="sgn(i_err)"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="PllShaping" description="PLL phase-error shaping">
      <Enumeration>
        <Item name="paper" value="1" description="eps + eps^3/3 (eq. 27 as printed)"/>
        <Item name="asin" value="2" description="asin(eps): exact inverse of the normalised phase detector"/>
        <Item name="linear" value="3" description="eps"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="SpeedErrorUnit" description="which speed the speed PI&apos;s error is measured in">
      <Enumeration>
        <Item name="mechanical" value="1" description="rad/s mechanical"/>
        <Item name="electrical" value="2" description="rad/s electrical (eq. 32 as printed)"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="OffsetCalibration" description="when the current sensors&apos; offsets are measured at standstill">
      <Enumeration>
        <Item name="auto" value="1" description="with tuning.mode = auto (a drive built from a nameplate), not with manual tuning"/>
        <Item name="on" value="2" description="always"/>
        <Item name="off" value="3" description="never: the measured currents are used as they come"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="StartupMode" description="start-up sequence">
      <Enumeration>
        <Item name="direct" value="1" description="closed loop from standstill with estimated angle 0 (the paper&apos;s)"/>
        <Item name="if_ramp" value="2" description="align, I/f ramp, convergence check, blended handover (unknown initial angle)"/>
        <Item name="identify" value="3" description="measure R_s, L_s, psi_f (and J when motor.J = 0) with the motor connected, auto-tune from them, then start as if_ramp; needs only motor.pole_pairs, motor.i_rated, motor.n_rated"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="LossOfLockAction" description="reaction to loss of lock, stall, pull-out or a failed start">
      <Enumeration>
        <Item name="ignore" value="1" description="no supervision: keep running closed loop (the paper&apos;s behaviour)"/>
        <Item name="restart" value="2" description="log a warning and re-enter the start-up sequence; stop after startup.max_restarts"/>
        <Item name="stop" value="3" description="log a warning, zero voltage, and end the simulation (fmi2Discard, Terminated = true)"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="FlyingStart" description="when a start first catches a rotor that may still turn">
      <Enumeration>
        <Item name="off" value="1" description="never: every start aligns (a turning rotor is braked first)"/>
        <Item name="auto" value="2" description="once the drive has run: on every later enable and every restart"/>
        <Item name="always" value="3" description="on every start, the first one too (a simulation that begins with the rotor turning)"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="SafeState" description="the inverter&apos;s state in fault and above the bus speed">
      <Enumeration>
        <Item name="gates_off" value="1" description="all six switches off (pwm_enable false): the motor coasts; above the bus speed its back-EMF rectifies into the DC link"/>
        <Item name="short_circuit" value="2" description="the three lower switches on (pwm_enable true, duty 0): an active short circuit, about psi_f/L_s of current at speed, no charge into the DC link"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="IfsmoSwitch" description="IFSMO switching function">
      <Enumeration>
        <Item name="boundary_layer" value="1" description="sgn(s) outside the layer, tanh(pi s/Delta) inside, eq. (6)"/>
        <Item name="sign" value="2" description="sgn(s) everywhere (the surface without its boundary layer)"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="IfsmoSurface" description="IFSMO sliding surface">
      <Enumeration>
        <Item name="power" value="1" description="s = i_err + chi |i_err|^gamma sgn(i_err), eq. (7)"/>
        <Item name="linear" value="2" description="s = i_err (chi = 0: the boundary layer alone)"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="PllSelect" description="PLL phase detector">
      <Enumeration>
        <Item name="by_observer" value="1" description="normalised for IFSMO, fixed-gain for FSMO, atan2 tracker for SMO_LPF"/>
        <Item name="normalised" value="2" description="normalised, speed-scheduled PLL with either full-order observer"/>
        <Item name="fixed" value="3" description="fixed-gain PLL designed at pll.omega_design with either full-order observer"/>
      </Enumeration>
    </SimpleType>
  </TypeDefinitions>
  <LogCategories>
    <Category name="logEvents" description="FMI calls and events"/>
    <Category name="logStatusWarning" description="warnings"/>
    <Category name="logStatusError" description="errors"/>
    <Category name="logStatusFatal" description="fatal errors"/>
    <Category name="logAll" description="everything"/>
    <Category name="logController" description="controller supervision: lock, start-up, parameter changes"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="0.1" stepSize="1e-6"/>
  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="i_a" valueReference="1" description="measured phase current a" causality="input" variability="continuous">
      <Real unit="A" min="-100000.0" max="100000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="i_b" valueReference="2" description="measured phase current b" causality="input" variability="continuous">
      <Real unit="A" min="-100000.0" max="100000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="i_c" valueReference="3" description="measured phase current c" causality="input" variability="continuous">
      <Real unit="A" min="-100000.0" max="100000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="u_dc" valueReference="4" description="DC-link voltage: sets the voltage limit u_dc/sqrt(3) and the duty cycles" causality="input" variability="continuous">
      <Real unit="V" min="0.0" max="100000.0" start="300.0"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="speed_ref" valueReference="5" description="mechanical speed reference" causality="input" variability="continuous">
      <Real unit="rad/s" displayUnit="rpm" min="-100000.0" max="100000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="enable" valueReference="6" description="false: zero voltage, controller and observer held in reset" causality="input" variability="discrete">
      <Boolean start="true"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="u_a" valueReference="20" description="phase voltage command a (phase to star point, average over the next sample)" causality="output" variability="continuous" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="u_b" valueReference="21" description="phase voltage command b (phase to star point)" causality="output" variability="continuous" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="u_c" valueReference="22" description="phase voltage command c (phase to star point)" causality="output" variability="continuous" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <!-- index 10 -->
    <ScalarVariable name="u_alpha" valueReference="23" description="voltage command, alpha axis" causality="output" variability="continuous" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <!-- index 11 -->
    <ScalarVariable name="u_beta" valueReference="24" description="voltage command, beta axis" causality="output" variability="continuous" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <!-- index 12 -->
    <ScalarVariable name="duty_a" valueReference="25" description="PWM duty cycle of phase a in [0, 1] (centred SVPWM)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- index 13 -->
    <ScalarVariable name="duty_b" valueReference="26" description="PWM duty cycle of phase b in [0, 1] (centred SVPWM)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- index 14 -->
    <ScalarVariable name="duty_c" valueReference="27" description="PWM duty cycle of phase c in [0, 1] (centred SVPWM)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- index 15 -->
    <ScalarVariable name="theta_est" valueReference="28" description="estimated electrical rotor angle (d axis from alpha), wrapped to [0, 2pi)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- index 16 -->
    <ScalarVariable name="omega_est" valueReference="29" description="estimated electrical speed" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 17 -->
    <ScalarVariable name="speed_est" valueReference="30" description="estimated mechanical speed" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s" displayUnit="rpm"/>
    </ScalarVariable>
    <!-- index 18 -->
    <ScalarVariable name="e_alpha_est" valueReference="31" description="estimated back-EMF, alpha axis" causality="output" variability="continuous" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <!-- index 19 -->
    <ScalarVariable name="e_beta_est" valueReference="32" description="estimated back-EMF, beta axis" causality="output" variability="continuous" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <!-- index 20 -->
    <ScalarVariable name="i_d" valueReference="33" description="measured current, d axis of the estimated frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <!-- index 21 -->
    <ScalarVariable name="i_q" valueReference="34" description="measured current, q axis of the estimated frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <!-- index 22 -->
    <ScalarVariable name="i_d_ref" valueReference="35" description="d-current reference (0)" causality="output" variability="continuous" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <!-- index 23 -->
    <ScalarVariable name="i_q_ref" valueReference="36" description="q-current reference from the speed controller" causality="output" variability="continuous" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <!-- index 24 -->
    <ScalarVariable name="observer_locked" valueReference="37" description="true while the estimate is trusted: speed above startup.lock_omega_min, the EMF on the estimated q axis with the sign of the speed and a magnitude consistent with psi_f*speed, PLL error small, all for startup.lock_time" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <!-- index 25 -->
    <ScalarVariable name="startup_phase" valueReference="38" description="phase of the start-up sequence" causality="output" variability="discrete" initial="calculated">
      <Enumeration declaredType="StartupPhase"/>
    </ScalarVariable>
    <!-- index 26 -->
    <ScalarVariable name="pwm_enable" valueReference="39" description="true while the inverter must switch over the interval the voltage outputs are for; false: all six switches off (the plant&apos;s input of the same name opens them; the voltage outputs are then 0 and the duties 0.5, which a plant without that input takes as a short circuit)" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <!-- index 27 -->
    <ScalarVariable name="tuned.observer.k" valueReference="40" description="observer.k in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <!-- index 28 -->
    <ScalarVariable name="tuned.observer.m" valueReference="41" description="observer.m in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <!-- index 29 -->
    <ScalarVariable name="tuned.observer.chi" valueReference="42" description="observer.chi in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- index 30 -->
    <ScalarVariable name="tuned.observer.gamma" valueReference="43" description="observer.gamma in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- index 31 -->
    <ScalarVariable name="tuned.observer.Delta" valueReference="44" description="observer.Delta in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <!-- index 32 -->
    <ScalarVariable name="tuned.observer.lpf_min" valueReference="45" description="observer.lpf_min in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 33 -->
    <ScalarVariable name="tuned.pll.lambda0" valueReference="46" description="pll.lambda0 in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 34 -->
    <ScalarVariable name="tuned.pll.omega_crit" valueReference="47" description="pll.omega_crit in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 35 -->
    <ScalarVariable name="tuned.pll.lambda_min" valueReference="48" description="pll.lambda_min in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 36 -->
    <ScalarVariable name="tuned.pll.omega_design" valueReference="49" description="pll.omega_design in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 37 -->
    <ScalarVariable name="tuned.pll.lambda_atan" valueReference="50" description="pll.lambda_atan in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 38 -->
    <ScalarVariable name="tuned.pll.midpoint" valueReference="51" description="pll.midpoint in use (1 = true)" causality="output" variability="discrete" initial="calculated">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- index 39 -->
    <ScalarVariable name="tuned.current_ctrl.kp" valueReference="52" description="current_ctrl.kp in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="V/A"/>
    </ScalarVariable>
    <!-- index 40 -->
    <ScalarVariable name="tuned.current_ctrl.ki" valueReference="53" description="current_ctrl.ki in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="V/(A.s)"/>
    </ScalarVariable>
    <!-- index 41 -->
    <ScalarVariable name="tuned.speed_ctrl.kp" valueReference="54" description="speed_ctrl.kp in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="A.s/rad"/>
    </ScalarVariable>
    <!-- index 42 -->
    <ScalarVariable name="tuned.speed_ctrl.ki" valueReference="55" description="speed_ctrl.ki in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="A/rad"/>
    </ScalarVariable>
    <!-- index 43 -->
    <ScalarVariable name="tuned.speed_ctrl.i_max" valueReference="56" description="speed_ctrl.i_max in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <!-- index 44 -->
    <ScalarVariable name="tuned.speed_ctrl.int_band" valueReference="57" description="speed_ctrl.int_band in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 45 -->
    <ScalarVariable name="tuned.speed_ctrl.ramp_rate" valueReference="58" description="speed_ctrl.ramp_rate in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="rad/s2"/>
    </ScalarVariable>
    <!-- index 46 -->
    <ScalarVariable name="tuned.startup.virtual_resistance" valueReference="59" description="startup.virtual_resistance in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="Ohm"/>
    </ScalarVariable>
    <!-- index 47 -->
    <ScalarVariable name="tuned.control.delay_comp" valueReference="60" description="control.delay_comp in use (1 = true)" causality="output" variability="discrete" initial="calculated">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- index 48 -->
    <ScalarVariable name="tuned.startup.lock_omega_min" valueReference="61" description="startup.lock_omega_min in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 49 -->
    <ScalarVariable name="tuned.startup.lock_time" valueReference="62" description="startup.lock_time in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- index 50 -->
    <ScalarVariable name="tuned.startup.align_current" valueReference="63" description="startup.align_current in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <!-- index 51 -->
    <ScalarVariable name="tuned.startup.align_time" valueReference="64" description="startup.align_time in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- index 52 -->
    <ScalarVariable name="tuned.startup.ramp_current" valueReference="65" description="startup.ramp_current in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <!-- index 53 -->
    <ScalarVariable name="tuned.startup.ramp_time" valueReference="66" description="startup.ramp_time in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- index 54 -->
    <ScalarVariable name="tuned.startup.handover_speed" valueReference="67" description="startup.handover_speed in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 55 -->
    <ScalarVariable name="tuned.startup.check_time" valueReference="68" description="startup.check_time in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- index 56 -->
    <ScalarVariable name="tuned.startup.check_timeout" valueReference="69" description="startup.check_timeout in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- index 57 -->
    <ScalarVariable name="tuned.startup.handover_time" valueReference="70" description="startup.handover_time in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- index 58 -->
    <ScalarVariable name="tuned.startup.fault_time" valueReference="71" description="startup.fault_time in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- index 59 -->
    <ScalarVariable name="tuned.speed_ctrl.accel_ff" valueReference="72" description="speed_ctrl.accel_ff in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="A.s2/rad"/>
    </ScalarVariable>
    <!-- index 60 -->
    <ScalarVariable name="tuned.speed_ctrl.noise_limit" valueReference="77" description="speed_ctrl.noise_limit in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <!-- index 61 -->
    <ScalarVariable name="tuned.current_ctrl.i_min" valueReference="76" description="current_ctrl.i_min in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <!-- index 62 -->
    <ScalarVariable name="tuned.control.offset_cal" valueReference="75" description="current-sensor offset calibration in use (1 = true)" causality="output" variability="discrete" initial="calculated">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- index 63 -->
    <ScalarVariable name="tuned.startup.if_integral" valueReference="74" description="startup.if_integral in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="V/(A.s)"/>
    </ScalarVariable>
    <!-- index 64 -->
    <ScalarVariable name="tuned.control.dead_time_band" valueReference="73" description="control.dead_time_band in use" causality="output" variability="discrete" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <!-- index 65 -->
    <ScalarVariable name="id.R_s" valueReference="80" description="identified stator resistance per phase (0 until measured)" causality="output" variability="discrete" initial="calculated">
      <Real unit="Ohm"/>
    </ScalarVariable>
    <!-- index 66 -->
    <ScalarVariable name="id.L_s" valueReference="81" description="identified stator inductance per phase, mean of the d and q axes (0 until measured)" causality="output" variability="discrete" initial="calculated">
      <Real unit="H"/>
    </ScalarVariable>
    <!-- index 67 -->
    <ScalarVariable name="id.psi_f" valueReference="82" description="identified magnet flux linkage (0 until measured; the I/f estimate first, the closed-loop one when done)" causality="output" variability="discrete" initial="calculated">
      <Real unit="Wb"/>
    </ScalarVariable>
    <!-- index 68 -->
    <ScalarVariable name="id.J" valueReference="83" description="identified inertia, or motor.J when given (0 until known)" causality="output" variability="discrete" initial="calculated">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <!-- index 69 -->
    <ScalarVariable name="id.done" valueReference="84" description="identification finished and the identified values are applied" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <!-- index 70 -->
    <ScalarVariable name="id.L_d" valueReference="85" description="identified d-axis inductance (0 until measured)" causality="output" variability="discrete" initial="calculated">
      <Real unit="H"/>
    </ScalarVariable>
    <!-- index 71 -->
    <ScalarVariable name="id.L_q" valueReference="86" description="identified q-axis inductance (0 until measured)" causality="output" variability="discrete" initial="calculated">
      <Real unit="H"/>
    </ScalarVariable>
    <!-- index 72 -->
    <ScalarVariable name="id.dead_time" valueReference="210" description="identified blanking time of the inverter, from its error voltage at standstill (0 until measured, when control.dead_time is given, without control.dead_time_comp, or below 0.05 % of control.Ts)" causality="output" variability="discrete" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- index 73 -->
    <ScalarVariable name="id_stage" valueReference="87" description="stage of the self-commissioning" causality="output" variability="discrete" initial="calculated">
      <Enumeration declaredType="IdStage"/>
    </ScalarVariable>
    <!-- index 74 -->
    <ScalarVariable name="motor.R_s" valueReference="100" description="stator resistance assumed by the controller" causality="parameter" variability="tunable" initial="exact">
      <Real unit="Ohm" min="0.0" max="1000.0" start="0.205"/>
    </ScalarVariable>
    <!-- index 75 -->
    <ScalarVariable name="motor.L_s" valueReference="101" description="stator inductance assumed by the controller (must be &gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="H" min="1e-9" max="10.0" start="0.0001"/>
    </ScalarVariable>
    <!-- index 76 -->
    <ScalarVariable name="motor.psi_f" valueReference="102" description="permanent-magnet flux linkage assumed by the controller" causality="parameter" variability="tunable" initial="exact">
      <Real unit="Wb" min="1e-6" max="100.0" start="0.25"/>
    </ScalarVariable>
    <!-- index 77 -->
    <ScalarVariable name="motor.pole_pairs" valueReference="103" description="pole pairs p (omega_e = p*omega_m)" causality="parameter" variability="tunable" initial="exact">
      <Integer min="1" max="100" start="4"/>
    </ScalarVariable>
    <!-- index 78 -->
    <ScalarVariable name="motor.J" valueReference="104" description="rotor + load inertia; 0 = unknown (auto tuning then uses a speed controller designed for a wide inertia range)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="kg.m2" min="0.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 79 -->
    <ScalarVariable name="motor.i_rated" valueReference="105" description="rated phase current, amplitude (peak = sqrt(2) x rms): sets the current limit (1.35 x) and the start-up currents in auto tuning" causality="parameter" variability="tunable" initial="exact">
      <Real unit="A" min="1e-6" max="100000.0" start="30.0"/>
    </ScalarVariable>
    <!-- index 80 -->
    <ScalarVariable name="motor.n_rated" valueReference="106" description="rated mechanical speed: the speed range auto tuning designs the observer and the PLL for" causality="parameter" variability="tunable" initial="exact">
      <Real unit="rad/s" displayUnit="rpm" min="1e-6" max="100000.0" start="104.71975511965977"/>
    </ScalarVariable>
    <!-- index 81 -->
    <ScalarVariable name="motor.L_d" valueReference="107" description="d-axis inductance of a salient (interior-PM) rotor; 0 = motor.L_s. Give both motor.L_d and motor.L_q, or neither; when given they win over motor.L_s" causality="parameter" variability="tunable" initial="exact">
      <Real unit="H" min="0.0" max="10.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 82 -->
    <ScalarVariable name="motor.L_q" valueReference="108" description="q-axis inductance of a salient (interior-PM) rotor; 0 = motor.L_s (see motor.L_d)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="H" min="0.0" max="10.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 83 -->
    <ScalarVariable name="tuning.mode" valueReference="156" description="auto: every gain derived from the motor data and control.Ts (values in use: the tuned.* outputs); manual: the gains as set" causality="parameter" variability="fixed" initial="exact">
      <Enumeration declaredType="TuningMode" start="2"/>
    </ScalarVariable>
    <!-- index 84 -->
    <ScalarVariable name="tuning.current_bandwidth" valueReference="157" description="auto tuning: current-loop bandwidth, at most 0.25/control.Ts; 0 = 5 x the top electrical speed (1.25 x rated), at least 2pi x 50 Hz, at most 0.25/control.Ts" causality="parameter" variability="tunable" initial="exact">
      <Real unit="rad/s" min="0.0" max="100000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 85 -->
    <ScalarVariable name="tuning.speed_bandwidth" valueReference="158" description="auto tuning: speed-loop bandwidth; 0 = a fifth of the smaller of the current-loop and PLL bandwidths" causality="parameter" variability="tunable" initial="exact">
      <Real unit="rad/s" min="0.0" max="100000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 86 -->
    <ScalarVariable name="tuning.observer_bandwidth" valueReference="159" description="auto tuning: EMF-tracking bandwidth of the observer (the PLL gets half of it); 0 = 24 x the top electrical speed (1.25 x rated); at most 0.25/control.Ts" causality="parameter" variability="tunable" initial="exact">
      <Real unit="rad/s" min="0.0" max="100000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 87 -->
    <ScalarVariable name="observer.kind" valueReference="110" description="back-EMF observer: IFSMO, FSMO or SMO_LPF" causality="parameter" variability="fixed" initial="exact">
      <Enumeration declaredType="ObserverKind" start="1"/>
    </ScalarVariable>
    <!-- index 88 -->
    <ScalarVariable name="observer.k" valueReference="111" description="current-observer switching gain k (Table 2); must exceed the back-EMF amplitude" causality="parameter" variability="tunable" initial="exact">
      <Real unit="V" min="1e-6" max="100000.0" start="200.0"/>
    </ScalarVariable>
    <!-- index 89 -->
    <ScalarVariable name="observer.m" valueReference="112" description="EMF-observer gain m (Table 2); tracking bandwidth M = m/(k*L_s)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="V" min="1e-6" max="100000.0" start="125.0"/>
    </ScalarVariable>
    <!-- index 90 -->
    <ScalarVariable name="observer.chi" valueReference="113" description="IFSMO sliding surface s = i_err + chi*|i_err|^gamma*sgn(i_err): weight chi (unit A^(1-gamma)); 0 gives s = i_err" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="0.0" max="1000.0" start="2.0"/>
    </ScalarVariable>
    <!-- index 91 -->
    <ScalarVariable name="observer.gamma" valueReference="114" description="IFSMO sliding surface s = i_err + chi*|i_err|^gamma*sgn(i_err): exponent gamma, 0 &lt; gamma &lt;= 1" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="0.001" max="1.0" start="0.6"/>
    </ScalarVariable>
    <!-- index 92 -->
    <ScalarVariable name="observer.Delta" valueReference="115" description="boundary-layer thickness Delta: below this current error the injection is smooth (tanh) instead of switching; the sampled observer needs Delta &gt; pi*k*T_s/(2*L_s); not given in the paper" causality="parameter" variability="tunable" initial="exact">
      <Real unit="A" min="1e-6" max="1000000.0" start="50.0"/>
    </ScalarVariable>
    <!-- index 93 -->
    <ScalarVariable name="observer.fsmo_switch" valueReference="116" description="FSMO switching function: saturation sat(i_err/Delta) or sign" causality="parameter" variability="tunable" initial="exact">
      <Enumeration declaredType="FsmoSwitch" start="1"/>
    </ScalarVariable>
    <!-- index 94 -->
    <ScalarVariable name="observer.lpf_ratio" valueReference="117" description="SMO_LPF: low-pass cut-off as a multiple of the estimated electrical speed" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="0.001" max="1000.0" start="2.0"/>
    </ScalarVariable>
    <!-- index 95 -->
    <ScalarVariable name="observer.lpf_min" valueReference="118" description="SMO_LPF: lowest low-pass cut-off" causality="parameter" variability="tunable" initial="exact">
      <Real unit="rad/s" min="0.001" max="1000000.0" start="2000.0"/>
    </ScalarVariable>
    <!-- index 96 -->
    <ScalarVariable name="pll.lambda0" valueReference="120" description="PLL bandwidth lambda0 above the critical speed (poles s^2 + 2 lambda s + lambda^2)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="rad/s" min="0.001" max="10000000.0" start="6000.0"/>
    </ScalarVariable>
    <!-- index 97 -->
    <ScalarVariable name="pll.omega_crit" valueReference="121" description="critical electrical speed omega_Delta below which lambda is scheduled down (Table 2: 10)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="rad/s" min="0.001" max="100000.0" start="10.0"/>
    </ScalarVariable>
    <!-- index 98 -->
    <ScalarVariable name="pll.lambda_min" valueReference="122" description="floor of the scheduled PLL bandwidth (&lt;= pll.lambda0)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="rad/s" min="0.001" max="10000000.0" start="200.0"/>
    </ScalarVariable>
    <!-- index 99 -->
    <ScalarVariable name="pll.shaping" valueReference="123" description="phase-error shaping: paper (eps + eps^3/3), asin or linear" causality="parameter" variability="tunable" initial="exact">
      <Enumeration declaredType="PllShaping" start="2"/>
    </ScalarVariable>
    <!-- index 100 -->
    <ScalarVariable name="pll.omega_design" valueReference="124" description="FSMO fixed-gain PLL: electrical speed its gains are designed at" causality="parameter" variability="tunable" initial="exact">
      <Real unit="rad/s" min="0.001" max="1000000.0" start="418.87902047863906"/>
    </ScalarVariable>
    <!-- index 101 -->
    <ScalarVariable name="pll.lambda_atan" valueReference="126" description="SMO_LPF: bandwidth of the angle tracker on atan2 of the filtered EMF" causality="parameter" variability="tunable" initial="exact">
      <Real unit="rad/s" min="0.001" max="10000000.0" start="2000.0"/>
    </ScalarVariable>
    <!-- index 102 -->
    <ScalarVariable name="pll.midpoint" valueReference="125" description="phase detector at the middle of the sample interval (theta_est + omega_est*T_s/2): removes the omega*T_s/2 angle offset of the forward-Euler observer" causality="parameter" variability="tunable" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <!-- index 103 -->
    <ScalarVariable name="current_ctrl.kp" valueReference="130" description="current PI proportional gain k_pc (Table 2)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="V/A" min="0.0" max="10000.0" start="0.3"/>
    </ScalarVariable>
    <!-- index 104 -->
    <ScalarVariable name="current_ctrl.ki" valueReference="131" description="current PI integral gain k_ic (Table 2)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="V/(A.s)" min="0.0" max="1000000000.0" start="400.0"/>
    </ScalarVariable>
    <!-- index 105 -->
    <ScalarVariable name="current_ctrl.i_min" valueReference="208" description="smallest current vector magnitude in closed loop: the d axis supplies the rest, negative (no torque on a surface-mounted rotor); keeps the phase currents&apos; signs clear for the blanking compensation; 0 = off (not set by auto tuning; 4 * the tuned control.dead_time_band is the value the documentation derives)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="A" min="0.0" max="100000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 106 -->
    <ScalarVariable name="current_ctrl.emf_feedforward" valueReference="132" description="add the estimated back-EMF and the omega*L_s cross-coupling as voltage feed-forward" causality="parameter" variability="tunable" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <!-- index 107 -->
    <ScalarVariable name="speed_ctrl.kp" valueReference="140" description="speed PI proportional gain K1 (A per rad/s of speed error)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="A.s/rad" min="0.0" max="10000.0" start="0.5"/>
    </ScalarVariable>
    <!-- index 108 -->
    <ScalarVariable name="speed_ctrl.ki" valueReference="141" description="speed PI integral gain K2 (A per rad of integrated speed error)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="A/rad" min="0.0" max="1000000000.0" start="62.5"/>
    </ScalarVariable>
    <!-- index 109 -->
    <ScalarVariable name="speed_ctrl.i_max" valueReference="142" description="limit of the q-current reference" causality="parameter" variability="tunable" initial="exact">
      <Real unit="A" min="1e-6" max="100000.0" start="100.0"/>
    </ScalarVariable>
    <!-- index 110 -->
    <ScalarVariable name="speed_ctrl.error_unit" valueReference="143" description="unit of the speed error the speed PI acts on: mechanical rad/s, or electrical rad/s as printed in the paper (speed_ctrl.kp and ki then act pole_pairs times stronger)" causality="parameter" variability="tunable" initial="exact">
      <Enumeration declaredType="SpeedErrorUnit" start="1"/>
    </ScalarVariable>
    <!-- index 111 -->
    <ScalarVariable name="speed_ctrl.int_band" valueReference="144" description="speed-PI integration band b: the integrand is the error within the band, sgn(x)*b*(b/|x|)^2 beyond it (no wind-up during a start)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="rad/s" min="1e-9" max="1000000.0" start="5.0"/>
    </ScalarVariable>
    <!-- index 112 -->
    <ScalarVariable name="speed_ctrl.ramp_rate" valueReference="145" description="slew-rate limit of the speed reference in closed loop (mechanical); 0 = none" causality="parameter" variability="tunable" initial="exact">
      <Real unit="rad/s2" min="0.0" max="1000000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 113 -->
    <ScalarVariable name="speed_ctrl.noise_limit" valueReference="209" description="largest 3-sigma of q current the speed PI&apos;s proportional part may take from the speed estimate&apos;s noise: the drive measures that noise while it runs and scales the speed PI&apos;s bandwidth down until it holds (auto tuning: speed_ctrl.i_max - motor.i_rated, at least 0.1 * speed_ctrl.i_max); 0 = off" causality="parameter" variability="tunable" initial="exact">
      <Real unit="A" min="0.0" max="100000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 114 -->
    <ScalarVariable name="speed_ctrl.accel_ff" valueReference="146" description="acceleration feed-forward J/K_t: the q-current reference gets this times the acceleration of the ramped speed reference; 0 = none" causality="parameter" variability="tunable" initial="exact">
      <Real unit="A.s2/rad" min="0.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 115 -->
    <ScalarVariable name="control.Ts" valueReference="150" description="sample period T_s of observer, PLL and controllers" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" displayUnit="us" min="1e-9" max="0.01" start="1e-6"/>
    </ScalarVariable>
    <!-- index 116 -->
    <ScalarVariable name="control.voltage_limit" valueReference="151" description="limit |u_alpha_beta| to u_dc/sqrt(3) (linear SVPWM)" causality="parameter" variability="tunable" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <!-- index 117 -->
    <ScalarVariable name="control.delay_comp" valueReference="152" description="rotate the inverse-Park angle by omega_est*(0.5 + n_delay)*T_s" causality="parameter" variability="tunable" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <!-- index 118 -->
    <ScalarVariable name="control.n_delay" valueReference="153" description="computation delay in samples for the delay compensation (1 for this FMU)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="0.0" max="10.0" start="1.0"/>
    </ScalarVariable>
    <!-- index 119 -->
    <ScalarVariable name="control.dead_time" valueReference="154" description="blanking (dead) time of the inverter, at most a quarter of control.Ts; 0 = none, or, with control.dead_time_comp in startup.mode = identify, identified at standstill (id.dead_time) and compensated from then on" causality="parameter" variability="tunable" initial="exact">
      <Real unit="s" displayUnit="us" min="0.0" max="0.001" start="0.0"/>
    </ScalarVariable>
    <!-- index 120 -->
    <ScalarVariable name="control.dead_time_comp" valueReference="155" description="compensate the blanking time in the duty cycles (false: the observer is fed the voltage the blanking leaves, the duties are not changed)" causality="parameter" variability="tunable" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <!-- index 121 -->
    <ScalarVariable name="control.offset_cal" valueReference="207" description="measure the current sensors&apos; per-phase offsets at standstill (64 to 256 samples at zero voltage with the switches open, as many as the noise needs, before the first pulse and again while enable is false) and subtract them; an offset beyond 10 % of speed_ctrl.i_max is a fault" causality="parameter" variability="tunable" initial="exact">
      <Enumeration declaredType="OffsetCalibration" start="1"/>
    </ScalarVariable>
    <!-- index 122 -->
    <ScalarVariable name="control.dead_time_band" valueReference="147" description="phase current over which the sign used for the blanking error goes from -1 to +1 (auto tuning: 5 % of motor.i_rated)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="A" min="1e-9" max="100000.0" start="0.5"/>
    </ScalarVariable>
    <!-- index 123 -->
    <ScalarVariable name="startup.mode" valueReference="160" description="start-up sequence: direct (the paper&apos;s), if_ramp (unknown rotor angle) or identify (measure the motor first)" causality="parameter" variability="fixed" initial="exact">
      <Enumeration declaredType="StartupMode" start="1"/>
    </ScalarVariable>
    <!-- index 124 -->
    <ScalarVariable name="startup.lock_omega_min" valueReference="161" description="lock check: minimum |omega_est| (electrical)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="rad/s" min="0.0" max="100000.0" start="20.0"/>
    </ScalarVariable>
    <!-- index 125 -->
    <ScalarVariable name="startup.lock_emf_tol" valueReference="162" description="lock check: allowed relative mismatch of |e_est| and psi_f*|omega_est|" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="1e-6" max="10.0" start="0.25"/>
    </ScalarVariable>
    <!-- index 126 -->
    <ScalarVariable name="startup.lock_angle_tol" valueReference="163" description="lock check: allowed PLL phase error" causality="parameter" variability="tunable" initial="exact">
      <Real unit="rad" displayUnit="deg" min="1e-6" max="1.6" start="0.2"/>
    </ScalarVariable>
    <!-- index 127 -->
    <ScalarVariable name="startup.lock_time" valueReference="176" description="lock check: time it must pass before observer_locked is set (also the time after which an estimate 180 deg off is corrected)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="s" min="0.0" max="10.0" start="0.001"/>
    </ScalarVariable>
    <!-- index 128 -->
    <ScalarVariable name="startup.align_current" valueReference="164" description="if_ramp align: current magnitude along the align axis (voltage mode, damped by current_ctrl.kp as a virtual resistance; &lt;= speed_ctrl.i_max)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="A" min="0.0" max="100000.0" start="30.0"/>
    </ScalarVariable>
    <!-- index 129 -->
    <ScalarVariable name="startup.virtual_resistance" valueReference="177" description="align and I/f: virtual resistance of the voltage-mode current control (damps the rotor&apos;s swing); 0 = current_ctrl.kp" causality="parameter" variability="tunable" initial="exact">
      <Real unit="Ohm" min="0.0" max="10000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 130 -->
    <ScalarVariable name="startup.if_integral" valueReference="206" description="I/f: integral gain of the voltage-mode current control in the forced frame (holds the current a load angle&apos;s back-EMF would take away; slow beside the rotor&apos;s swing); 0 = none" causality="parameter" variability="tunable" initial="exact">
      <Real unit="V/(A.s)" min="0.0" max="1000000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 131 -->
    <ScalarVariable name="startup.align_time" valueReference="165" description="if_ramp align: total time (first third 90 deg behind the final axis)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="s" min="0.0" max="10.0" start="0.1"/>
    </ScalarVariable>
    <!-- index 132 -->
    <ScalarVariable name="startup.ramp_current" valueReference="166" description="if_ramp I/f: magnitude of the forced current vector (&lt;= speed_ctrl.i_max)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="A" min="1e-6" max="100000.0" start="30.0"/>
    </ScalarVariable>
    <!-- index 133 -->
    <ScalarVariable name="startup.ramp_time" valueReference="167" description="if_ramp I/f: time of the raised-cosine speed ramp from 0 to the handover speed" causality="parameter" variability="tunable" initial="exact">
      <Real unit="s" min="0.0" max="100.0" start="0.06"/>
    </ScalarVariable>
    <!-- index 134 -->
    <ScalarVariable name="startup.handover_speed" valueReference="168" description="if_ramp: mechanical forced speed at which the convergence check runs (capped by |speed_ref|)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="rad/s" displayUnit="rpm" min="1e-6" max="100000.0" start="15.707963267948966"/>
    </ScalarVariable>
    <!-- index 135 -->
    <ScalarVariable name="startup.check_band" valueReference="169" description="convergence check: |omega_est - omega_forced| &lt;= band*|omega_forced| (MCSDK: 1/16)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="1e-6" max="0.5" start="0.0625"/>
    </ScalarVariable>
    <!-- index 136 -->
    <ScalarVariable name="startup.check_time" valueReference="170" description="convergence check: time of consecutive passes before the handover (N = check_time/Ts)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="s" min="0.0" max="10.0" start="0.01"/>
    </ScalarVariable>
    <!-- index 137 -->
    <ScalarVariable name="startup.check_timeout" valueReference="171" description="convergence check: a start fails if it has not passed this long after the ramp" causality="parameter" variability="tunable" initial="exact">
      <Real unit="s" min="0.0" max="100.0" start="0.1"/>
    </ScalarVariable>
    <!-- index 138 -->
    <ScalarVariable name="startup.handover_time" valueReference="172" description="handover: time over which the open-loop d-current is blended out (speed PI preset to the open-loop torque current)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="s" min="0.0" max="10.0" start="0.01"/>
    </ScalarVariable>
    <!-- index 139 -->
    <ScalarVariable name="startup.on_loss_of_lock" valueReference="173" description="reaction to loss of lock, stall, pull-out (in the low-speed I/f) or failed start: ignore, restart or stop" causality="parameter" variability="tunable" initial="exact">
      <Enumeration declaredType="LossOfLockAction" start="1"/>
    </ScalarVariable>
    <!-- index 140 -->
    <ScalarVariable name="startup.fault_time" valueReference="174" description="loss of lock (observer_locked false while |speed_ref| is observable) or stall (speed PI saturated, error not decreasing) must last this long" causality="parameter" variability="tunable" initial="exact">
      <Real unit="s" min="0.0" max="10.0" start="0.01"/>
    </ScalarVariable>
    <!-- index 141 -->
    <ScalarVariable name="startup.max_restarts" valueReference="175" description="on_loss_of_lock = restart: stop after this many restarts (counted from enable)" causality="parameter" variability="tunable" initial="exact">
      <Integer min="0" max="1000" start="3"/>
    </ScalarVariable>
    <!-- index 142 -->
    <ScalarVariable name="startup.flying_start" valueReference="178" description="when a start (if_ramp) first catches a rotor that may still turn: off, auto (after the drive has run: later enables and restarts) or always" causality="parameter" variability="tunable" initial="exact">
      <Enumeration declaredType="FlyingStart" start="2"/>
    </ScalarVariable>
    <!-- index 143 -->
    <ScalarVariable name="startup.safe_state" valueReference="179" description="the inverter&apos;s state in fault and while the rotor turns faster than the DC link can hold: gates_off or short_circuit" causality="parameter" variability="tunable" initial="exact">
      <Enumeration declaredType="SafeState" start="1"/>
    </ScalarVariable>
    <!-- index 144 -->
    <ScalarVariable name="observer.ifsmo_switch" valueReference="190" description="IFSMO switching function: boundary_layer (eq. 6) or sign (the surface alone, which is then the FSMO&apos;s sign function)" causality="parameter" variability="tunable" initial="exact">
      <Enumeration declaredType="IfsmoSwitch" start="1"/>
    </ScalarVariable>
    <!-- index 145 -->
    <ScalarVariable name="observer.ifsmo_surface" valueReference="191" description="IFSMO sliding surface: power (eq. 7) or linear (s = i_err, the boundary layer alone, as chi = 0 also in auto tuning)" causality="parameter" variability="tunable" initial="exact">
      <Enumeration declaredType="IfsmoSurface" start="1"/>
    </ScalarVariable>
    <!-- index 146 -->
    <ScalarVariable name="pll.select" valueReference="192" description="PLL phase detector: by_observer, or normalised / fixed with either full-order observer (SMO_LPF keeps its atan2 tracker)" causality="parameter" variability="tunable" initial="exact">
      <Enumeration declaredType="PllSelect" start="1"/>
    </ScalarVariable>
    <!-- index 147 -->
    <ScalarVariable name="speed_obs.enable" valueReference="200" description="speed observer: the PLL&apos;s loop filter replaced by the equation of motion, driven by the torque 1.5*p*psi_f*i_q and the PLL&apos;s angle error, with a load-torque state (needs motor.J &gt; 0)" causality="parameter" variability="tunable" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <!-- index 148 -->
    <ScalarVariable name="speed_obs.bandwidth_ratio" valueReference="201" description="speed observer: its triple pole as a multiple of the PLL&apos;s scheduled bandwidth" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="0.001" max="1000.0" start="1.0"/>
    </ScalarVariable>
    <!-- index 149 -->
    <ScalarVariable name="speed_obs.load_feedforward" valueReference="205" description="speed observer: feed the estimated load torque forward into the q-current reference (it also holds the torque of an inertia error, so the speed loop sees the rotor it was designed for)" causality="parameter" variability="tunable" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <!-- index 150 -->
    <ScalarVariable name="start_ref.enable" valueReference="202" description="closed-loop speed reference limited to the acceleration start_ref.current_ratio*speed_ctrl.i_max gives motor.J, jerk-limited, its torque current fed forward (needs motor.J &gt; 0; replaces speed_ctrl.ramp_rate)" causality="parameter" variability="tunable" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <!-- index 151 -->
    <ScalarVariable name="start_ref.current_ratio" valueReference="203" description="start reference: share of speed_ctrl.i_max its acceleration may use (the rest is left to the speed PI)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="1e-6" max="1.0" start="0.8"/>
    </ScalarVariable>
    <!-- index 152 -->
    <ScalarVariable name="start_ref.jerk_time" valueReference="204" description="start reference: time from zero to full acceleration; 0 = 2*motor.L_s/current_ctrl.kp (two current-loop time constants)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="s" min="0.0" max="10.0" start="0.0"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="7" dependencies=""/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies=""/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="12" dependencies=""/>
      <Unknown index="13" dependencies=""/>
      <Unknown index="14" dependencies=""/>
      <Unknown index="15" dependencies=""/>
      <Unknown index="16" dependencies=""/>
      <Unknown index="17" dependencies=""/>
      <Unknown index="18" dependencies=""/>
      <Unknown index="19" dependencies=""/>
      <Unknown index="20" dependencies=""/>
      <Unknown index="21" dependencies=""/>
      <Unknown index="22" dependencies=""/>
      <Unknown index="23" dependencies=""/>
      <Unknown index="24" dependencies=""/>
      <Unknown index="25" dependencies=""/>
      <Unknown index="26" dependencies=""/>
      <Unknown index="27" dependencies=""/>
      <Unknown index="28" dependencies=""/>
      <Unknown index="29" dependencies=""/>
      <Unknown index="30" dependencies=""/>
      <Unknown index="31" dependencies=""/>
      <Unknown index="32" dependencies=""/>
      <Unknown index="33" dependencies=""/>
      <Unknown index="34" dependencies=""/>
      <Unknown index="35" dependencies=""/>
      <Unknown index="36" dependencies=""/>
      <Unknown index="37" dependencies=""/>
      <Unknown index="38" dependencies=""/>
      <Unknown index="39" dependencies=""/>
      <Unknown index="40" dependencies=""/>
      <Unknown index="41" dependencies=""/>
      <Unknown index="42" dependencies=""/>
      <Unknown index="43" dependencies=""/>
      <Unknown index="44" dependencies=""/>
      <Unknown index="45" dependencies=""/>
      <Unknown index="46" dependencies=""/>
      <Unknown index="47" dependencies=""/>
      <Unknown index="48" dependencies=""/>
      <Unknown index="49" dependencies=""/>
      <Unknown index="50" dependencies=""/>
      <Unknown index="51" dependencies=""/>
      <Unknown index="52" dependencies=""/>
      <Unknown index="53" dependencies=""/>
      <Unknown index="54" dependencies=""/>
      <Unknown index="55" dependencies=""/>
      <Unknown index="56" dependencies=""/>
      <Unknown index="57" dependencies=""/>
      <Unknown index="58" dependencies=""/>
      <Unknown index="59" dependencies=""/>
      <Unknown index="60" dependencies=""/>
      <Unknown index="61" dependencies=""/>
      <Unknown index="62" dependencies=""/>
      <Unknown index="63" dependencies=""/>
      <Unknown index="64" dependencies=""/>
      <Unknown index="65" dependencies=""/>
      <Unknown index="66" dependencies=""/>
      <Unknown index="67" dependencies=""/>
      <Unknown index="68" dependencies=""/>
      <Unknown index="69" dependencies=""/>
      <Unknown index="70" dependencies=""/>
      <Unknown index="71" dependencies=""/>
      <Unknown index="72" dependencies=""/>
      <Unknown index="73" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="7" dependencies=""/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies=""/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="12" dependencies=""/>
      <Unknown index="13" dependencies=""/>
      <Unknown index="14" dependencies=""/>
      <Unknown index="15" dependencies=""/>
      <Unknown index="16" dependencies=""/>
      <Unknown index="17" dependencies=""/>
      <Unknown index="18" dependencies=""/>
      <Unknown index="19" dependencies=""/>
      <Unknown index="20" dependencies=""/>
      <Unknown index="21" dependencies=""/>
      <Unknown index="22" dependencies=""/>
      <Unknown index="23" dependencies=""/>
      <Unknown index="24" dependencies=""/>
      <Unknown index="25" dependencies=""/>
      <Unknown index="26" dependencies=""/>
      <Unknown index="27" dependencies=""/>
      <Unknown index="28" dependencies=""/>
      <Unknown index="29" dependencies=""/>
      <Unknown index="30" dependencies=""/>
      <Unknown index="31" dependencies=""/>
      <Unknown index="32" dependencies=""/>
      <Unknown index="33" dependencies=""/>
      <Unknown index="34" dependencies=""/>
      <Unknown index="35" dependencies=""/>
      <Unknown index="36" dependencies=""/>
      <Unknown index="37" dependencies=""/>
      <Unknown index="38" dependencies=""/>
      <Unknown index="39" dependencies=""/>
      <Unknown index="40" dependencies=""/>
      <Unknown index="41" dependencies=""/>
      <Unknown index="42" dependencies=""/>
      <Unknown index="43" dependencies=""/>
      <Unknown index="44" dependencies=""/>
      <Unknown index="45" dependencies=""/>
      <Unknown index="46" dependencies=""/>
      <Unknown index="47" dependencies=""/>
      <Unknown index="48" dependencies=""/>
      <Unknown index="49" dependencies=""/>
      <Unknown index="50" dependencies=""/>
      <Unknown index="51" dependencies=""/>
      <Unknown index="52" dependencies=""/>
      <Unknown index="53" dependencies=""/>
      <Unknown index="54" dependencies=""/>
      <Unknown index="55" dependencies=""/>
      <Unknown index="56" dependencies=""/>
      <Unknown index="57" dependencies=""/>
      <Unknown index="58" dependencies=""/>
      <Unknown index="59" dependencies=""/>
      <Unknown index="60" dependencies=""/>
      <Unknown index="61" dependencies=""/>
      <Unknown index="62" dependencies=""/>
      <Unknown index="63" dependencies=""/>
      <Unknown index="64" dependencies=""/>
      <Unknown index="65" dependencies=""/>
      <Unknown index="66" dependencies=""/>
      <Unknown index="67" dependencies=""/>
      <Unknown index="68" dependencies=""/>
      <Unknown index="69" dependencies=""/>
      <Unknown index="70" dependencies=""/>
      <Unknown index="71" dependencies=""/>
      <Unknown index="72" dependencies=""/>
      <Unknown index="73" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
