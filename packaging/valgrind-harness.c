/* C-call harness for packaging/valgrind-check: loads one FMU binary with dlopen and runs
 * CYCLES x (instantiate -> setup -> init -> STEPS steps with set/get -> FMU state get,
 * serialize, deserialize, set, free -> a few refused calls -> reset -> free), as a C host does.
 * Usage: valgrind-harness SO GUID CYCLES STEPS IN_VR OUT_VR */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *C;
typedef void (*Logger)(void *, const char *, int, const char *, const char *, ...);
typedef struct { Logger logger; void *a, *f, *s, *env; } Cb;
static long n_msgs;
static void logger(void *env, const char *name, int st, const char *cat, const char *fmt, ...) {
  (void)env; (void)name; (void)st; (void)cat; (void)fmt; n_msgs++;
}
#define SYM(T, n) __typeof__(T) n = (__typeof__(T))dlsym(h, #n); if (!n) { fprintf(stderr, "no %s\n", #n); return 2; }
#define CHECK(x, want) do { int _s = (x); if (_s != (want)) { \
  fprintf(stderr, "cycle %d: %s returned %d, expected %d\n", i, #x, _s, want); return 1; } } while (0)

int main(int argc, char **argv) {
  if (argc != 7) { fprintf(stderr, "usage\n"); return 2; }
  void *h = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
  if (!h) { fprintf(stderr, "%s\n", dlerror()); return 2; }
  const char *guid = argv[2];
  int cycles = atoi(argv[3]), steps = atoi(argv[4]);
  unsigned in_vr = (unsigned)atoi(argv[5]), out_vr = (unsigned)atoi(argv[6]);
  SYM(C (*)(const char *, int, const char *, const char *, const Cb *, int, int), fmi2Instantiate)
  SYM(void (*)(C), fmi2FreeInstance)
  SYM(int (*)(C, int, double, double, int, double), fmi2SetupExperiment)
  SYM(int (*)(C), fmi2EnterInitializationMode)
  SYM(int (*)(C), fmi2ExitInitializationMode)
  SYM(int (*)(C), fmi2Reset)
  SYM(int (*)(C), fmi2Terminate)
  SYM(int (*)(C, int, size_t, const char **), fmi2SetDebugLogging)
  SYM(int (*)(C, const unsigned *, size_t, const double *), fmi2SetReal)
  SYM(int (*)(C, const unsigned *, size_t, double *), fmi2GetReal)
  SYM(int (*)(C, double, double, int), fmi2DoStep)
  SYM(int (*)(C, void **), fmi2GetFMUstate)
  SYM(int (*)(C, void *), fmi2SetFMUstate)
  SYM(int (*)(C, void **), fmi2FreeFMUstate)
  SYM(int (*)(C, void *, size_t *), fmi2SerializedFMUstateSize)
  SYM(int (*)(C, void *, char *, size_t), fmi2SerializeFMUstate)
  SYM(int (*)(C, const char *, size_t, void **), fmi2DeSerializeFMUstate)
  Cb cb = {logger, NULL, NULL, NULL, NULL};
  const double ts = 1e-6;
  for (int i = 0; i < cycles; i++) {
    char name[32];
    snprintf(name, sizeof name, "%%s%%n cycle %d", i);
    C c = fmi2Instantiate(name, 1, guid, "file:///tmp/a b/", &cb, 0, i % 2);
    if (!c) { fprintf(stderr, "cycle %d: instantiate failed\n", i); return 1; }
    if (fmi2Instantiate(name, 1, "{wrong}", NULL, &cb, 0, 0) != NULL) return 1;
    const char *cats[] = {"logAll", "nope"};
    CHECK(fmi2SetDebugLogging(c, 1, 2, cats), 3);
    CHECK(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), 0);
    CHECK(fmi2EnterInitializationMode(c), 0);
    CHECK(fmi2ExitInitializationMode(c), 0);
    double v = 1.0, y = 0.0;
    unsigned bad = 999999;
    for (int k = 0; k < steps; k++) {
      v = (k % 7) * 0.5;
      CHECK(fmi2SetReal(c, &in_vr, 1, &v), 0);
      CHECK(fmi2DoStep(c, k * ts, ts, 1), 0);
      CHECK(fmi2GetReal(c, &out_vr, 1, &y), 0);
    }
    CHECK(fmi2SetReal(c, &bad, 1, &v), 3);
    CHECK(fmi2DoStep(c, 0.5, ts, 1), 3);
    void *s = NULL, *d = NULL;
    size_t n = 0;
    CHECK(fmi2GetFMUstate(c, &s), 0);
    CHECK(fmi2SerializedFMUstateSize(c, s, &n), 0);
    char *buf = malloc(n);
    CHECK(fmi2SerializeFMUstate(c, s, buf, n), 0);
    CHECK(fmi2DeSerializeFMUstate(c, buf, n - 1, &d), 3);
    CHECK(fmi2DeSerializeFMUstate(c, buf, n, &d), 0);
    CHECK(fmi2SetFMUstate(c, d), 0);
    free(buf);
    CHECK(fmi2FreeFMUstate(c, &s), 0);
    CHECK(fmi2FreeFMUstate(c, &s), 0);
    CHECK(fmi2FreeFMUstate(c, &d), 0);
    if (i % 3 == 0) {
      CHECK(fmi2Terminate(c), 0);
      CHECK(fmi2Reset(c), 0);
      CHECK(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), 0);
    }
    fmi2FreeInstance(c);
    fmi2FreeInstance(NULL);
  }
  printf("%d cycles of %d steps, %ld log messages\n", cycles, steps, n_msgs);
  dlclose(h);
  return 0;
}
