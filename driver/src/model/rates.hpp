#pragma once
// The pressure model's rates and powers at one particle, from the operators' values: the one
// place these formulas are written (PressureModel and the integrators' passes call them).
namespace impsph::rates {

// a = -<grad p>/rho, per axis.
template <class T>
inline T acceleration(T grad_k, T rho) {
  return -grad_k / rho;
}
// d = -rho <div u>.
template <class T>
inline T density_rate(T div, T rho) {
  return -rho * div;
}
// The particle's kinetic power -V <grad p>.u (grad_u = <grad p>.u) and compression power
// -V p <div u>, in double.
inline double kinetic_power(double grad_u, double vol) { return -vol * grad_u; }
inline double compression_power(double div, double vol, double p) { return -vol * p * div; }

}  // namespace impsph::rates
