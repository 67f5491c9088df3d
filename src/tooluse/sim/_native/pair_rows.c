/* The collision rows of tooluse.sim.ik._PairLimit, compiled (tooluse/sim/native.py).
 *
 * The same floating-point operations, in the same order, as the Python code of
 * _PairLimit.rows (one mj_geomDistance per pre-filtered pair, the unit normal and the
 * damper bound per pair, one mj_jac per moving body, row = sign * ((0 + n.J2) - n.J1)),
 * so the rows are bit for bit the Python ones: compile without contraction of a*b+c into
 * fused multiply-adds (-ffp-contract=off) and without -ffast-math. The pre-filter only
 * decides which pairs are asked; a pair it drops would not have been in reach.
 *
 * MuJoCo's functions come in as pointers (the caller takes them from the libmujoco that
 * the mujoco package loaded), so this file needs no MuJoCo header: it never reads
 * mjModel or mjData itself, only the arrays the caller passes.
 */
#include <math.h>
#include <stddef.h>

typedef double (*geom_distance_fn)(const void* m, void* d, int g1, int g2, double distmax,
                                   double* fromto);
typedef void (*jac_fn)(const void* m, const void* d, double* jacp, double* jacr,
                       const double* point, int body);

/* The pairs, constant for a pair set (arrays owned by the caller). kind: 0 bounded
 * (bounding spheres, then boxes), 1 unbounded (always asked), 2 geom 1 is a plane (the
 * height of geom 2's centre over it). */
typedef struct {
  int npairs;
  int nv;
  const int* g1;
  const int* g2;
  const int* b1;
  const int* b2;
  const unsigned char* mv1;
  const unsigned char* mv2;
  const unsigned char* kind;
  const double* reach;
  const double* cut;
  const double* margin;
  const double* rsum2;
  const double* plane_reach;
  const double* far;
  const double* h1;
  const double* h2;
  const double* rb1;
  const double* rb2;
} pair_setup;

/* distance from the centre of the other geom to the box of geom g (half extents h), less
 * the other's bounding radius: a lower bound of the pair's distance */
static double box_bound(const double* xmat, int g, const double* h, const double* d, double rb) {
  const double* r = xmat + 9 * (ptrdiff_t)g;
  double sq = 0.0;
  for (int j = 0; j < 3; j++) {
    double local = r[j] * d[0] + r[3 + j] * d[1] + r[6 + j] * d[2];
    double out = fabs(local) - h[j];
    if (out > 0.0) sq += out * out;
  }
  return sqrt(sq) - rb;
}

static int is_near(const pair_setup* s, int k, const double* xpos, const double* xmat) {
  const double* x1 = xpos + 3 * (ptrdiff_t)s->g1[k];
  const double* x2 = xpos + 3 * (ptrdiff_t)s->g2[k];
  double d[3] = {x2[0] - x1[0], x2[1] - x1[1], x2[2] - x1[2]};
  if (s->kind[k] == 1) return 1;
  if (s->kind[k] == 2) {
    const double* r = xmat + 9 * (ptrdiff_t)s->g1[k];  /* the plane's z axis: column 2 */
    return r[2] * d[0] + r[5] * d[1] + r[8] * d[2] <= s->plane_reach[k];
  }
  if (d[0] * d[0] + d[1] * d[1] + d[2] * d[2] > s->rsum2[k]) return 0;
  double b1 = box_bound(xmat, s->g1[k], s->h1 + 3 * (ptrdiff_t)k, d, s->rb2[k]);
  double b2 = box_bound(xmat, s->g2[k], s->h2 + 3 * (ptrdiff_t)k, d, s->rb1[k]);
  return (b1 > b2 ? b1 : b2) < s->far[k];
}

/* Writes one row (nv) and one bound per pair in reach into rows and bounds, in the pairs'
 * order; returns how many. jac1, jac2: scratch of 3 * nv each. */
int tooluse_pair_rows(const pair_setup* s, const void* m, void* d,
                      geom_distance_fn geom_distance, jac_fn jac,
                      const double* xpos, const double* xmat, double gain, double push,
                      int prefilter, double* jac1, double* jac2, double* rows,
                      double* bounds) {
  int n = 0;
  int nv = s->nv;
  double ft[6];
  for (int k = 0; k < s->npairs; k++) {
    if (prefilter && !is_near(s, k, xpos, xmat)) continue;
    int g1 = s->g1[k], g2 = s->g2[k];
    double dist = geom_distance(m, d, g1, g2, s->reach[k], ft);
    if (dist >= s->cut[k]) continue;
    double nx = ft[3] - ft[0], ny = ft[4] - ft[1], nz = ft[5] - ft[2];
    double norm = sqrt(nx * nx + ny * ny + nz * nz);
    double sign = dist >= 0 ? -1.0 : 1.0;
    if (norm < 1e-12) {
      /* touching exactly: along the line between the geoms' centres */
      const double* c1 = xpos + 3 * (ptrdiff_t)g1;
      const double* c2 = xpos + 3 * (ptrdiff_t)g2;
      nx = c2[0] - c1[0];
      ny = c2[1] - c1[1];
      nz = c2[2] - c1[2];
      norm = sqrt(nx * nx + ny * ny + nz * nz);
      sign = -1.0;
      if (norm < 1e-12) continue;
    }
    double n0 = nx / norm, n1 = ny / norm, n2 = nz / norm;
    double bound = gain * (dist - s->margin[k]);
    bounds[n] = (-push > bound) ? -push : bound;
    double* row = rows + (ptrdiff_t)n * nv;
    for (int c = 0; c < nv; c++) row[c] = 0.0;
    if (s->mv2[k]) {
      jac(m, d, jac2, NULL, ft + 3, s->b2[k]);
      for (int c = 0; c < nv; c++) {
        row[c] += (n0 * jac2[c] + n1 * jac2[nv + c]) + n2 * jac2[2 * nv + c];
      }
    }
    if (s->mv1[k]) {
      jac(m, d, jac1, NULL, ft, s->b1[k]);
      for (int c = 0; c < nv; c++) {
        row[c] -= (n0 * jac1[c] + n1 * jac1[nv + c]) + n2 * jac1[2 * nv + c];
      }
    }
    for (int c = 0; c < nv; c++) row[c] = sign * row[c];
    n++;
  }
  return n;
}

/* The closest pair of each class (CollisionModel.clearances): for every class its
 * smallest distance and that pair's index. In the pairs' order, as the Python loop: a
 * pair the caller's pre-filter marks near is asked, a pair not near enters at its reach
 * only as its class's first, and a pair replaces its class's entry when it is the first or
 * strictly closer. The pre-filter is the caller's (near), not the boxes of is_near: a
 * class whose pairs are all out of reach reports the reach of the first pair asked, which
 * depends on which pairs are asked when a class mixes margins. */
void tooluse_closest(const pair_setup* s, const void* m, void* d,
                     geom_distance_fn geom_distance, const unsigned char* near,
                     const int* pair_class, int nclass, double* best_dist, int* best_pair) {
  double ft[6];
  for (int c = 0; c < nclass; c++) best_pair[c] = -1;
  for (int k = 0; k < s->npairs; k++) {
    int c = pair_class[k];
    double dist;
    if (near[k]) {
      dist = geom_distance(m, d, s->g1[k], s->g2[k], s->reach[k], ft);
    } else if (best_pair[c] >= 0) {
      continue;
    } else {
      dist = s->reach[k];
    }
    if (best_pair[c] < 0 || dist < best_dist[c]) {
      best_dist[c] = dist;
      best_pair[c] = k;
    }
  }
}
