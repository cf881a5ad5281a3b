/* A small FMI 2.0 co-simulation master in C for the tests (tests/fmi/test_c_controller_fmu.py).

   Usage: c_master BINARY.so GUID VR_FILE MODE N [OUT.csv]
     MODE "loop":   co-simulates the controller FMU against a linear single-track plant (eq. 1,
                    forward Euler at the FMU's step, straight reference path y = 0, start 0.5 m
                    left of it with 0.05 rad heading) for N steps, writing t,steer_cmd per step;
                    the same loop in Python (the test) with the native controller must agree.
     MODE "plant-cycles": the "cycles" below for the plant FMU alone (same arguments as "plant"; OUT.csv unused).
     MODE "cycles": N times dlopen, instantiate, set up, initialise, step 10 times, terminate,
                    free, dlclose; exit 0 if every call returned fmi2OK.
     MODE "plant":  co-simulates the controller FMU against pathfollow's standalone dual-track plant FMU
                    (c_master CTRL.so GUID VR_FILE plant N OUT.csv PLANT.so PLANT_GUID; tests/fmi/test_c_plant_fmu.py)
                    on a circle of radius PF_CIRCLE="R v lf dt" (centre (0, R), counter-clockwise from the origin),
                    the plant started 0.5 m left of it with 0.05 rad heading at speed v: per control period the
                    measurement from the plant's outputs and the circle, the controller's doStep, then the plant's
                    doStep(dt) with steer = the command (an ideal actuator) and speed_target = v; writes
                    t,steer_cmd,x,y,yaw,vx,vy,yaw_rate per step. VR_FILE then has 16 more lines, the plant's
                    x0 y0 yaw0 speed0 internal_step steer speed_target x y yaw vx vy yaw_rate beta ay ax.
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

/* the circle's measurement, written out the same way in test_c_plant_fmu.py's Python loop */
static double wrap(double a) { return atan2(sin(a), cos(a)); }

static int plant_loop(const char *ctrl_so, const char *ctrl_guid, const fmi2ValueReference *in_vr, fmi2ValueReference cmd_vr, const char *plant_so,
                      const char *plant_guid, const fmi2ValueReference *pvr, int n, const char *out_file, const fmi2CallbackFunctions *cb) {
    double radius, v, lf, dt, start[5], y[9], u[18], cmd = 0.0, delta = 0.0, held[2];
    fmi2Component ctrl, plant;
    const char *circle = getenv("PF_CIRCLE");
    Api a, b;
    FILE *out;
    int k;
    if (!circle || sscanf(circle, "%lf %lf %lf %lf", &radius, &v, &lf, &dt) != 4) return 2;
    if (load(&a, ctrl_so) || load(&b, plant_so)) return 1;
    ctrl = a.instantiate("ctrl", fmi2CoSimulation, ctrl_guid, "", cb, fmi2False, fmi2False);
    plant = b.instantiate("plant", fmi2CoSimulation, plant_guid, "", cb, fmi2False, fmi2False);
    if (!ctrl || !plant) return 1;
    start[0] = 0.0; start[1] = 0.5; start[2] = 0.05; start[3] = v; start[4] = 0.001;  /* x0 y0 yaw0 speed0 internal_step */
    held[0] = 0.0; held[1] = v;
    CHECK(a.setup(ctrl, fmi2False, 0.0, 0.0, fmi2False, 0.0)) CHECK(a.enter_init(ctrl)) CHECK(a.exit_init(ctrl))
    CHECK(b.setup(plant, fmi2False, 0.0, 0.0, fmi2False, 0.0)) CHECK(b.enter_init(plant))
    CHECK(b.set_real(plant, pvr, 5, start)) CHECK(b.set_real(plant, pvr + 5, 2, held)) CHECK(b.exit_init(plant))
    out = fopen(out_file, "w");
    if (!out) return 2;
    for (k = 0; k < n; k++) {
        double t = k * dt, dxc, dyc, phi, he, xf, yf, phif;
        CHECK(b.get_real(plant, pvr + 7, 9, y))  /* x y yaw vx vy yaw_rate beta ay ax */
        dxc = y[0];
        dyc = y[1] - radius;
        phi = atan2(dxc, -dyc);
        he = wrap(y[2] - phi);
        xf = y[0] + lf * cos(y[2]);
        yf = y[1] + lf * sin(y[2]);
        phif = atan2(xf, radius - yf);
        /* x, y, yaw, vx, vy, yaw_rate, ay, beta, steer, s, e, e_psi, e_dot, kappa, v_ref, e_front, e_psi_front, s_front */
        u[0] = y[0]; u[1] = y[1]; u[2] = y[2]; u[3] = y[3]; u[4] = y[4]; u[5] = y[5]; u[6] = y[7]; u[7] = y[6]; u[8] = delta;
        u[9] = radius * phi; u[10] = radius - sqrt(dxc * dxc + dyc * dyc); u[11] = he; u[12] = y[3] * sin(he) + y[4] * cos(he);
        u[13] = 1.0 / radius; u[14] = v; u[15] = radius - sqrt(xf * xf + (yf - radius) * (yf - radius)); u[16] = wrap(y[2] - phif);
        u[17] = radius * phif;
        CHECK(a.set_real(ctrl, in_vr, 18, u)) CHECK(a.do_step(ctrl, t, dt, fmi2True)) CHECK(a.get_real(ctrl, &cmd_vr, 1, &cmd))
        fprintf(out, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", t, cmd, y[0], y[1], y[2], y[3], y[4], y[5]);
        delta = cmd;
        held[0] = delta;
        CHECK(b.set_real(plant, pvr + 5, 2, held)) CHECK(b.do_step(plant, t, dt, fmi2True))
    }
    fclose(out);
    CHECK(a.terminate(ctrl)) CHECK(b.terminate(plant))
    a.free_instance(ctrl);
    b.free_instance(plant);
    dlclose(a.dll);
    dlclose(b.dll);
    return 0;
}

/* N times: dlopen the plant FMU, instantiate, initialise, 10 steps of 10 ms with a steer input, terminate, free, dlclose */
static int plant_cycles(const char *plant_so, const char *plant_guid, const fmi2ValueReference *pvr, int n, const fmi2CallbackFunctions *cb) {
    int c, s;
    for (c = 0; c < n; c++) {
        double held[2], y[9];
        fmi2Component plant;
        Api b;
        if (load(&b, plant_so)) return 1;
        plant = b.instantiate("plant", fmi2CoSimulation, plant_guid, "", cb, fmi2False, fmi2False);
        if (!plant) return 1;
        CHECK(b.setup(plant, fmi2False, 0.0, 0.0, fmi2False, 0.0)) CHECK(b.enter_init(plant)) CHECK(b.exit_init(plant))
        for (s = 0; s < 10; s++) {
            held[0] = 0.01 * s; held[1] = 20.0;
            CHECK(b.set_real(plant, pvr + 5, 2, held)) CHECK(b.do_step(plant, 0.01 * s, 0.01, fmi2True)) CHECK(b.get_real(plant, pvr + 7, 9, y))
            if (!(y[5] == y[5])) return 1;
        }
        CHECK(b.terminate(plant))
        b.free_instance(plant);
        if (dlclose(b.dll) != 0) return 1;
    }
    printf("%d cycles ok\n", n);
    return 0;
}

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
    if (strcmp(argv[4], "plant") == 0 || strcmp(argv[4], "plant-cycles") == 0) {
        fmi2ValueReference pvr[16];
        for (k = 0; k < 16; k++) {
            if (fscanf(f, "%63s %u", name, &vr) != 2) return 2;
            pvr[k] = vr;
        }
        fclose(f);
        if (argc < 9) return 2;
        if (strcmp(argv[4], "plant-cycles") == 0) return plant_cycles(argv[7], argv[8], pvr, n, &cb);
        return plant_loop(argv[1], argv[2], in_vr, cmd_vr, argv[7], argv[8], pvr, n, argv[6], &cb);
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
