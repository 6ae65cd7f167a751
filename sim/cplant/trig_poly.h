/*
 * trig_poly.h -- sin and cos as the Taylor polynomials of sim/chain_vehicle.py (sin_poly, cos_poly):
 * the full chain's attitude trigonometry, the same bits in C and numpy (no libm call).
 */
#ifndef CFULL_TRIG_POLY_H
#define CFULL_TRIG_POLY_H

static inline double sin_poly(double x)
{
  const double x2 = x * x;
  double s = x2 * (1.0 / 362880.0) + (-1.0 / 5040.0);
  s = s * x2 + 1.0 / 120.0;
  s = s * x2 + (-1.0 / 6.0);
  return x + x * x2 * s;
}

static inline double cos_poly(double x)
{
  const double x2 = x * x;
  double c = x2 * (-1.0 / 3628800.0) + 1.0 / 40320.0;
  c = c * x2 + (-1.0 / 720.0);
  c = c * x2 + 1.0 / 24.0;
  c = c * x2 + (-0.5);
  return c * x2 + 1.0;
}

#endif /* CFULL_TRIG_POLY_H */
