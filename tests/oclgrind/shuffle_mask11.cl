// Oclgrind 21.10's false "uninitialized" report, reduced (docs/robustness.md, "Kernels under
// Oclgrind"). Lane 11 of a fully loaded float16 taken by a constant shuffle is reported as
// uninitialised; lanes 0-10 and 12-31 are not. Its uninitialised-value plugin compares each mask
// element with llvm::Value::UndefValueVal (a value-kind number, 11 in LLVM 14) instead of the
// mask's undefined marker (-1). The result itself is right (out[0] = 11).
//   OCLGRIND_BUILD_OPTIONS=-cl-opt-disable oclgrind-kernel --uninitialized shuffle_mask11.sim
kernel void mask11(global const float* in, global float* out) {
  float16 a = vload16(0, in), b = vload16(1, in);
  vstore16(__builtin_shufflevector(a, b, 11, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0), 0, out);
}
