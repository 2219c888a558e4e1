// refract: the kernel's buffers and the stores of its outputs, all generated from the tables of
// outputs.h (REFRACT_INPUTS, REFRACT_OUTPUTS): nothing here or in trace.cl names an output, and an
// output added to the table gets its parameter, its offset and its store from these lines.
// Compiled once per lane set, after the layout file whose element types it uses; the macros are
// the same every time, the store function is the set's.

// A buffer's element type, and its elements from one ray to the next, by KIND.
#define REFRACT_ELEMENT_VECTOR vec_store_t
#define REFRACT_ELEMENT_SCALAR scalar_t
#define REFRACT_ELEMENT_BYTE uchar
#define REFRACT_ELEMENT_INDEX int
#define REFRACT_STEP_VECTOR RAY_ELEMENTS
#define REFRACT_STEP_SCALAR 1
#define REFRACT_STEP_BYTE 1
#define REFRACT_STEP_INDEX 1

// Parameter and argument lists of every buffer in table order, inputs then outputs, each entry
// followed by a comma (the list goes on with the scalar parameters).
#define REFRACT_INPUT_PARAM(name, NAME, KIND, DEFAULT) __global const REFRACT_ELEMENT_##KIND *name,
#define REFRACT_OUTPUT_PARAM(name, NAME, KIND, DEFAULT) __global REFRACT_ELEMENT_##KIND *name,
#define REFRACT_ARG(name, NAME, KIND, DEFAULT) name,
#define REFRACT_INPUT_PARAMS REFRACT_INPUTS(REFRACT_INPUT_PARAM)
#define REFRACT_INPUT_ARGS REFRACT_INPUTS(REFRACT_ARG)
#define REFRACT_OUTPUT_PARAMS REFRACT_OUTPUTS(REFRACT_OUTPUT_PARAM)
#define REFRACT_OUTPUT_ARGS REFRACT_OUTPUTS(REFRACT_ARG)
// The kernel's own: each buffer followed by its offset in rays, the order in which the host sets
// them (set_kernel_args, src/engine/launch.cpp).
#define REFRACT_KERNEL_INPUT_PARAM(name, NAME, KIND, DEFAULT) \
  __global const REFRACT_ELEMENT_##KIND *name, ulong name##_offset,
#define REFRACT_KERNEL_OUTPUT_PARAM(name, NAME, KIND, DEFAULT) \
  __global REFRACT_ELEMENT_##KIND *name, ulong name##_offset,
#define REFRACT_KERNEL_BUFFER_PARAMS \
  REFRACT_INPUTS(REFRACT_KERNEL_INPUT_PARAM) REFRACT_OUTPUTS(REFRACT_KERNEL_OUTPUT_PARAM)
// Moves a kernel parameter to the batch's first ray; the _IF forms for the inputs every trace has
// (DEFAULT 1: the rays) and those only some effects read (DEFAULT 0).
#define REFRACT_SKIP_OFFSET(name, NAME, KIND, DEFAULT) name += REFRACT_STEP_##KIND * name##_offset;
#define REFRACT_SKIP_OFFSET_IF_DEFAULT(name, NAME, KIND, DEFAULT) \
  if (DEFAULT) REFRACT_SKIP_OFFSET(name, NAME, KIND, DEFAULT)
#define REFRACT_SKIP_OFFSET_IF_OPTIONAL(name, NAME, KIND, DEFAULT) \
  if (!(DEFAULT)) REFRACT_SKIP_OFFSET(name, NAME, KIND, DEFAULT)

// Whether this build writes an output: bit REFRACT_OUTPUT_BIT_<NAME> (outputs.h) of the build
// option REFRACT_OUTPUT_MASK. A compile-time constant, so an `if` on it leaves nothing of an
// output not written: neither its store nor the arithmetic only it needs, and its buffer (NULL)
// is never touched.
#define REFRACT_WRITES(NAME) ((REFRACT_OUTPUT_MASK >> REFRACT_OUTPUT_BIT_##NAME) & 1)

// One output's store, by KIND: directions in the layout's encoding, scalars and bytes as arrays.
#define REFRACT_STORE_VECTOR(p, v) REFRACT_FN(store_rays)(p, first, plane_stride, v, store_kind)
#define REFRACT_STORE_SCALAR(p, v) PUT_V(scalar_t, convert_scalar_v(v), p + first)
#define REFRACT_STORE_BYTE(p, v) PUT_V(uchar, refract_convert_uchar_v(v), p + first)
#define REFRACT_STORE(name, NAME, KIND, DEFAULT) \
  if (REFRACT_WRITES(NAME)) REFRACT_STORE_##KIND(name, o.name);

// Rays first .. first + REFRACT_LANES - 1 of every output this build writes. store_kind:
// REFRACT_STORE_UNALIGNED, _ALIGNED or _STREAMING (PUT, vector_io.cl); the kernel passes
// unaligned for one ray and for 4 lanes.
REFRACT_INLINE REFRACT_ALWAYS_INLINE void REFRACT_FN(store_outputs)(REFRACT_OUTPUT_PARAMS ulong first,
                                                             ulong plane_stride,
                                                             REFRACT_FN(ray_result) o,
                                                             int store_kind) {
  REFRACT_OUTPUTS(REFRACT_STORE)
}
