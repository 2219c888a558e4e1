// Oclgrind 21.10: bytes written by clEnqueueWriteBuffer at a nonzero offset stay marked
// uninitialised (docs/robustness.md, "Kernels under Oclgrind"). Built by hand, not by CMake:
//   g++ -DCL_TARGET_OPENCL_VERSION=120 write_offset_repro.cpp -o wo -lOpenCL
//   oclgrind --uninitialized ./wo     # three 4-byte writes: reported, out 1 1
//   oclgrind --uninitialized ./wo 1   # one 12-byte write: not reported
#include <CL/cl.h>

#include <cstdio>
const char* src =
    "kernel void k(global const float* in, global float* out) { out[0] = in[1] > 0.5f ? 1.0f : "
    "2.0f; out[1] = in[2] > 0.5f ? 1.0f : 2.0f; }";
int main(int argc, char**) {
  cl_platform_id p;
  clGetPlatformIDs(1, &p, nullptr);
  cl_device_id d;
  clGetDeviceIDs(p, CL_DEVICE_TYPE_ALL, 1, &d, nullptr);
  cl_int e;
  cl_context c = clCreateContext(nullptr, 1, &d, nullptr, nullptr, &e);
  cl_command_queue q = clCreateCommandQueue(c, d, 0, &e);
  cl_program pr = clCreateProgramWithSource(c, 1, &src, nullptr, &e);
  clBuildProgram(pr, 1, &d, "", nullptr, nullptr);
  cl_kernel k = clCreateKernel(pr, "k", &e);
  cl_mem in = clCreateBuffer(c, CL_MEM_READ_ONLY, 12, nullptr, &e),
         out = clCreateBuffer(c, CL_MEM_WRITE_ONLY, 8, nullptr, &e);
  float v[3] = {1, 1, 1};
  if (argc > 1)
    clEnqueueWriteBuffer(q, in, CL_TRUE, 0, 12, v, 0, nullptr, nullptr);
  else {
    clEnqueueWriteBuffer(q, in, CL_TRUE, 0, 4, v, 0, nullptr, nullptr);
    clEnqueueWriteBuffer(q, in, CL_TRUE, 4, 4, v + 1, 0, nullptr, nullptr);
    clEnqueueWriteBuffer(q, in, CL_TRUE, 8, 4, v + 2, 0, nullptr, nullptr);
  }
  clSetKernelArg(k, 0, sizeof in, &in);
  clSetKernelArg(k, 1, sizeof out, &out);
  size_t g = 1;
  clEnqueueNDRangeKernel(q, k, 1, nullptr, &g, nullptr, 0, nullptr, nullptr);
  float r[2];
  clEnqueueReadBuffer(q, out, CL_TRUE, 0, 8, r, 0, nullptr, nullptr);
  printf("out %g %g\n", r[0], r[1]);
}
