/* refract: the one orientation rule, read by the host (C++) and the kernels (OpenCL C) alike.
 *
 * N points into medium 1 (index eta1). A ray with I·N > 0 leaves medium 2 for medium 1 (the
 * formulas use -N and eta = eta2/eta1); every other ray, I·N < 0 and also I·N = +0 or -0,
 * enters medium 2 from medium 1 (N as given, eta = eta1/eta2). The choice matters for a grazing
 * ray with I·N = 0: entering, it is refracted at the critical angle into medium 2 (or totally
 * reflected where eta1 > eta2); taken as leaving, it would see the other ratio. It is made once
 * here so that the kernels, the host checks and the command line's summary agree.
 * REFRACT_LEAVING(i_dot_n) is that test, on a dot product of any type (and lane-wise on OpenCL
 * vectors, where it yields -1 for true). The kernels apply it to the exact sign of I·N for the
 * values given (kernels/types/vec3.cl, refract_dot3_positive), the host to refract::dot_sign:
 * never to a rounded dot product, whose sign is wrong for many near-grazing rays.
 */
#ifndef REFRACT_ORIENTATION_H
#define REFRACT_ORIENTATION_H
#define REFRACT_LEAVING(i_dot_n) ((i_dot_n) > 0)
#endif
