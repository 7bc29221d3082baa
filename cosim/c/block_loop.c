/* A block of the co-simulation master's steps in C (cosim/compiled_loop.py drives it; cosim/master.py documents the
 * algorithm). Per step k, in the master's order: the plant's outputs vector copied into the recorder's row, the
 * controller's inputs taken from it by an index map (the measurement noise added, if any), the FMU's fmi2SetReal and
 * fmi2GetReal (its outputs placed into the command's vector, NaN where the FMU has none), the plant's step with the
 * command's first forces held, the FMU's
 * fmi2DoStep(t_k, H), the row's time and applied forces. t_k = t0 + k H, the Python loop's expression (built without FMA
 * contraction: the same bits). Nothing here knows the plant or the FMU beyond function pointers, buffers and the
 * index maps it is given.
 *
 * The block hands back to Python at the first step that is not routine: an FMI status above warning (the Python loop
 * raises there), a plant step whose status is not 0 (end-stop contact, a failure: the Python plant handles it), or the
 * requested number of steps done. */
#include <math.h>
#include <stddef.h>
#include <string.h>
#include <time.h>

typedef int (*plant_step_fn)(void *plant, long k);
typedef int (*set_real_fn)(void *component, const unsigned int *vr, size_t n, const double *values);
typedef int (*get_real_fn)(void *component, const unsigned int *vr, size_t n, double *values);
typedef int (*do_step_fn)(void *component, double t, double H, int no_set_prior);

/* What a block needs and what it reports; the layout is cosim/compiled_loop.py's _Block (ctypes). */
typedef struct {
  /* the plant: its step(plant, k) with the forces staged in `forces`, its outputs vector `y` after each step */
  plant_step_fn step;
  void *plant;
  const double *y;
  long y_size;
  double *forces;
  long n_forces;
  long plant_k; /* the plant's own step index of the block's first step (advanced here) */
  /* the controller's inputs vector: inputs[target[i]] = y[source[i]], the rest (the reference) kept */
  double *inputs;
  const long *source;
  const long *target;
  long n_map;
  /* the measurement noise, if any (noise_adds NULL: none), as cosim/input_noise.py's InputNoise.apply adds it: per step a
   * row of n_in additions (-0.0 where none), then each quaternion group at rot_at[g] turned by its rotation dq, the
   * group's 4 numbers at turns + 4 (g turn_stride + turn_row + step) */
  const double *noise_adds;
  const double *turns;
  const long *rot_at;
  long n_rot, turn_row, turn_stride;
  /* the FMU */
  set_real_fn set_real;
  get_real_fn get_real;
  do_step_fn do_step;
  void *component;
  const unsigned int *in_vr;
  double *in_values;
  long n_in;
  const unsigned int *out_vr;
  double *out_values;
  long n_out;
  const long *out_places; /* out_values[i] goes to command[out_places[i]] */
  const double *command_fill; /* the command's vector before the FMU's outputs are placed (NaN) */
  long command_size;
  /* the recorder's rows: row_size numbers each, the plant's vector at plant_at, the command's at command_at, the applied
   * forces at applied_at, the time at 0 */
  double *rows;
  long row_size, plant_at, command_at, applied_at;
  double t0, H;
  /* the result: rows done (whole steps), plant steps done with status 0, why it stopped (0: the steps asked for;
   * 1: fmi2SetReal, 2: fmi2GetReal, 3: the plant's step, 4: fmi2DoStep) and that call's status, seconds spent */
  long done, plant_done;
  int phase, status;
  double in_plant, in_controller; /* accumulated over blocks (the row's copies are in these: the recording is Python's) */
} Block;

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The inputs with step i's noise into in_values: InputNoise.apply's additions, then turned() of each quaternion group
 * (the same operations in the same order on the same doubles, no FMA contraction: the same bits). */
static void add_noise(Block *b, long i) {
  const double *adds = b->noise_adds + i * b->n_in;
  for (long j = 0; j < b->n_in; ++j) b->in_values[j] = b->inputs[j] + adds[j];
  for (long g = 0; g < b->n_rot; ++g) {
    double *q = b->in_values + b->rot_at[g];
    const double *dq = b->turns + 4 * (g * b->turn_stride + b->turn_row + i);
    const double c = dq[0], b1 = dq[1], b2 = dq[2], b3 = dq[3];
    const double a0 = q[0], a1 = q[1], a2 = q[2], a3 = q[3];
    const double w = a0 * c - (a1 * b1 + a2 * b2 + a3 * b3);
    const double x = a0 * b1 + c * a1 + (a2 * b3 - a3 * b2);
    const double y = a0 * b2 + c * a2 + (a3 * b1 - a1 * b3);
    const double z = a0 * b3 + c * a3 + (a1 * b2 - a2 * b1);
    const double norm = sqrt(w * w + x * x + y * y + z * z);
    q[0] = w / norm, q[1] = x / norm, q[2] = y / norm, q[3] = z / norm;
  }
}

/* Steps k0 .. k0 + n - 1 (fewer when one hands back: b->phase says why). */
__attribute__((visibility("default"))) void block_run(Block *b, long k0, long n) {
  b->done = b->plant_done = 0;
  b->phase = b->status = 0;
  for (long k = k0; k < k0 + n; ++k) {
    const double t = b->t0 + (double)k * b->H;
    double *row = b->rows + b->done * b->row_size;
    double *command = row + b->command_at;
    const double t_a = now();
    memcpy(row + b->plant_at, b->y, (size_t)b->y_size * sizeof(double)); /* y = plant.outputs() */
    const double t_b = now();
    const double *y = row + b->plant_at;
    for (long i = 0; i < b->n_map; ++i) b->inputs[b->target[i]] = y[b->source[i]];
    if (b->noise_adds == NULL) {
      memcpy(b->in_values, b->inputs, (size_t)b->n_in * sizeof(double));
    } else {
      add_noise(b, b->done);
    }
    int status = b->set_real(b->component, b->in_vr, (size_t)b->n_in, b->in_values);
    if (status > 1) {
      b->phase = 1, b->status = status;
      b->in_controller += now() - t_b, b->in_plant += t_b - t_a;
      return;
    }
    status = b->get_real(b->component, b->out_vr, (size_t)b->n_out, b->out_values);
    if (status > 1) {
      b->phase = 2, b->status = status;
      b->in_controller += now() - t_b, b->in_plant += t_b - t_a;
      return;
    }
    memcpy(command, b->command_fill, (size_t)b->command_size * sizeof(double));
    for (long i = 0; i < b->n_out; ++i) command[b->out_places[i]] = b->out_values[i];
    memcpy(b->forces, command, (size_t)b->n_forces * sizeof(double));
    row[0] = t; /* the row whole before the plant's step: a hand-back there records it after the Python plant's part */
    memcpy(row + b->applied_at, command, (size_t)b->n_forces * sizeof(double));
    const double t_c = now();
    status = b->step(b->plant, b->plant_k);
    const double t_d = now();
    b->in_plant += (t_b - t_a) + (t_d - t_c);
    if (status != 0) {
      b->phase = 3, b->status = status;
      b->in_controller += t_c - t_b;
      return;
    }
    ++b->plant_k, ++b->plant_done;
    status = b->do_step(b->component, t, b->H, 1);
    const double t_e = now();
    b->in_controller += (t_c - t_b) + (t_e - t_d);
    if (status > 1) {
      b->phase = 4, b->status = status;
      return;
    }
    ++b->done;
  }
}
