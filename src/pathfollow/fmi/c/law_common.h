/* Helpers every pathfollow C law shares, ports of pathfollow's Python (1:1, same operation order).

   pf_clip_steer: pathfollow/controllers/base.py clip_steer, the steering limit of eq. 14
   (|delta| <= max_steer_angle of the nominal car): delta clipped to +-limit, *side the
   side it saturates on (+1 upper, -1 lower, 0 inside); a NaN command becomes 0.
   pf_sign: pathfollow/controllers/equivalent.py sign (sign(0) = 0).
   pf_sliding_and_equivalent: eqs. 16 and 19, pathfollow/controllers/equivalent.py
   sliding_and_equivalent_of: s = e_dot + lambda*e,
   delta_EQ = (Cf+Cr)/Cf*beta + (lf*Cf-lr*Cr)/(Cf*v)*r + m/(mu*Cf)*Vx^2*rho - m/(mu*Cf)*lambda*e_dot,
   v = max(|Vx|, min_speed).
   pf_eq1_rates: eq. 1 (the design model), pathfollow/models/design_model.py eq1_rates:
   beta_dot = -(cf+cr)/(m v) beta - (1 + (lf cf - lr cr)/(m v^2)) r + cf/(m v) delta,
   r_dot = -(lf cf - lr cr)/Iz beta - (lf^2 cf + lr^2 cr)/(Iz v) r + lf cf/Iz delta. */

#ifndef PATHFOLLOW_LAW_COMMON_H
#define PATHFOLLOW_LAW_COMMON_H

#include <math.h>

static inline double pf_clip_steer(double delta, double limit, double *side) {
    if (delta > limit) { *side = 1.0; return limit; }
    if (delta < -limit) { *side = -1.0; return -limit; }
    *side = 0.0;
    if (delta != delta) return 0.0;
    return delta;
}

static inline double pf_sign(double x) { return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0); }

static inline void pf_sliding_and_equivalent(double vx, double e_dot, double e, double beta, double yaw_rate, double curvature, double lam,
                                             double min_speed, double g_beta, double g_yaw_rate, double k, double *s, double *eq) {
    double v = fabs(vx);
    if (min_speed > v) v = min_speed; /* Python's max(|vx|, min_speed): the first unless the second is greater */
    *s = e_dot + lam * e;
    *eq = g_beta * beta + g_yaw_rate / v * yaw_rate + k * vx * vx * curvature - k * lam * e_dot;
}

static inline void pf_eq1_rates(double m, double iz, double lf, double lr, double cf, double cr, double v, double beta, double r, double delta,
                                double *beta_dot, double *r_dot) {
    *beta_dot = -(cf + cr) / (m * v) * beta - (1.0 + (lf * cf - lr * cr) / (m * v * v)) * r + cf / (m * v) * delta;
    *r_dot = -(lf * cf - lr * cr) / iz * beta - (lf * lf * cf + lr * lr * cr) / (iz * v) * r + lf * cf / iz * delta;
}

#endif
