/* The sampled PD law of examples/Events/SampledDCMotorC.mdl, written in C: the same
 * arithmetic, in the same order, as the Modelica function PDLaw of SampledDCMotor.mdl,
 * so both examples give the same trajectories to round-off. */
static double pd_law(double error, double position, double previous, double kp, double kd,
                     double Ts)
{
    return kp * error - kd * (position - previous) / Ts;
}
