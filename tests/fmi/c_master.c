/* A small FMI 2.0 co-simulation master in C for the tests (tests/fmi/test_c_controller_fmu.py).

   Usage: c_master BINARY.so GUID VR_FILE MODE N [OUT.csv]
     MODE "loop":   co-simulates the controller FMU against a linear single-track plant (eq. 1,
                    forward Euler at the FMU's step, straight reference path y = 0, start 0.5 m
                    left of it with 0.05 rad heading) for N steps, writing t,steer_cmd per step;
                    the same loop in Python (the test) with the native controller must agree.
     MODE "cycles": N times dlopen, instantiate, set up, initialise, step 10 times, terminate,
                    free, dlclose; exit 0 if every call returned fmi2OK.
   VR_FILE: 19 lines "name vr" (the 18 inputs in Measurement order, then steer_cmd), read from
   the FMU's modelDescription by the test. The plant's numbers are the c-class car's (pathfollow's
   C_CLASS), given on the command line's environment by the test as PF_PLANT="m iz lf lr cf cr v dt" (cf, cr: axle stiffnesses times friction). */

#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category, fmi2String message, ...) {
    (void)env;
    fprintf(stderr, "[%s %d %s] %s\n", name, (int)status, category, message);
}

typedef struct {
    void *dll;
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2TerminateTYPE *terminate;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
} Api;

static int load(Api *a, const char *so) {
    a->dll = dlopen(so, RTLD_NOW | RTLD_LOCAL);
    if (!a->dll) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 1; }
#define SYM(field, name) if (!(*(void **)(&a->field) = dlsym(a->dll, name))) { fprintf(stderr, "missing %s\n", name); return 1; }
    SYM(instantiate, "fmi2Instantiate") SYM(free_instance, "fmi2FreeInstance") SYM(setup, "fmi2SetupExperiment")
    SYM(enter_init, "fmi2EnterInitializationMode") SYM(exit_init, "fmi2ExitInitializationMode") SYM(terminate, "fmi2Terminate")
    SYM(set_real, "fmi2SetReal") SYM(get_real, "fmi2GetReal") SYM(do_step, "fmi2DoStep")
    return 0;
}

#define CHECK(call) if ((call) != fmi2OK) { fprintf(stderr, "failed: %s\n", #call); return 1; }

int main(int argc, char **argv) {
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference in_vr[18], cmd_vr;
    char name[64];
    unsigned vr;
    int k, n;
    FILE *f;
    Api a;
    if (argc < 6) { fprintf(stderr, "usage: c_master BINARY GUID VR_FILE MODE N [OUT]\n"); return 2; }
    n = atoi(argv[5]);
    f = fopen(argv[3], "r");
    if (!f) return 2;
    for (k = 0; k < 19; k++) {
        if (fscanf(f, "%63s %u", name, &vr) != 2) return 2;
        if (k < 18) in_vr[k] = vr; else cmd_vr = vr;
    }
    fclose(f);
    if (strcmp(argv[4], "cycles") == 0) {
        double u[18] = {0}, y;
        int c, s;
        for (c = 0; c < n; c++) {
            fmi2Component comp;
            if (load(&a, argv[1])) return 1;
            comp = a.instantiate("ctrl", fmi2CoSimulation, argv[2], "", &cb, fmi2False, fmi2False);
            if (!comp) return 1;
            CHECK(a.setup(comp, fmi2False, 0.0, 0.0, fmi2False, 0.0)) CHECK(a.enter_init(comp)) CHECK(a.exit_init(comp))
            for (s = 0; s < 10; s++) {
                u[3] = 20.0; u[9] = 0.1 * s; u[12] = 0.01 * s;  /* vx, lateral_error, lateral_error_rate */
                CHECK(a.set_real(comp, in_vr, 18, u)) CHECK(a.do_step(comp, 0.01 * s, 0.01, fmi2True)) CHECK(a.get_real(comp, &cmd_vr, 1, &y))
            }
            CHECK(a.terminate(comp))
            a.free_instance(comp);
            if (dlclose(a.dll) != 0) return 1;
        }
        printf("%d cycles ok\n", n);
        return 0;
    }
    if (strcmp(argv[4], "loop") == 0) {
        double m, iz, lf, lr, cf, cr, v, dt, x = 0.0, y = 0.5, yaw = 0.05, beta = 0.0, r = 0.0, delta = 0.0, cmd = 0.0, t;
        double u[18];
        fmi2Component comp;
        const char *plant = getenv("PF_PLANT");
        FILE *out;
        if (!plant || sscanf(plant, "%lf %lf %lf %lf %lf %lf %lf %lf", &m, &iz, &lf, &lr, &cf, &cr, &v, &dt) != 8) return 2;
        if (load(&a, argv[1])) return 1;
        comp = a.instantiate("ctrl", fmi2CoSimulation, argv[2], "", &cb, fmi2False, fmi2False);
        if (!comp) return 1;
        CHECK(a.setup(comp, fmi2False, 0.0, 0.0, fmi2False, 0.0)) CHECK(a.enter_init(comp)) CHECK(a.exit_init(comp))
        out = fopen(argv[6], "w");
        if (!out) return 2;
        for (k = 0; k < n; k++) {
            double beta_dot = -(cf + cr) / (m * v) * beta - (1.0 + (lf * cf - lr * cr) / (m * v * v)) * r + cf / (m * v) * delta;
            double r_dot;
            t = k * dt;
            /* x, y, yaw, vx, vy, yaw_rate, ay, beta, steer, s, e, e_psi, e_dot, kappa, v_ref, e_front, e_psi_front, s_front */
            u[0] = x; u[1] = y; u[2] = yaw; u[3] = v; u[4] = v * beta; u[5] = r; u[6] = v * (beta_dot + r); u[7] = beta; u[8] = delta;
            u[9] = x; u[10] = y; u[11] = yaw; u[12] = v * sin(yaw + beta); u[13] = 0.0; u[14] = v;
            u[15] = y + lf * sin(yaw); u[16] = yaw; u[17] = x + lf * cos(yaw);
            CHECK(a.set_real(comp, in_vr, 18, u)) CHECK(a.do_step(comp, t, dt, fmi2True)) CHECK(a.get_real(comp, &cmd_vr, 1, &cmd))
            fprintf(out, "%.17g,%.17g\n", t, cmd);
            /* plant step with the command held over the step (an ideal actuator: steer = command) */
            delta = cmd;
            beta_dot = -(cf + cr) / (m * v) * beta - (1.0 + (lf * cf - lr * cr) / (m * v * v)) * r + cf / (m * v) * delta;
            r_dot = -(lf * cf - lr * cr) / iz * beta - (lf * lf * cf + lr * lr * cr) / (iz * v) * r + lf * cf / iz * delta;
            x += dt * v * cos(yaw + beta);
            y += dt * v * sin(yaw + beta);
            yaw += dt * r;
            beta += dt * beta_dot;
            r += dt * r_dot;
        }
        fclose(out);
        CHECK(a.terminate(comp))
        a.free_instance(comp);
        dlclose(a.dll);
        return 0;
    }
    return 2;
}
