#include "accuracy.hpp"

#include <map>
#include <vector>

#include "refract/accuracy.hpp"
#include "refract/error.hpp"
#include "refract/exact.hpp"
#include "refract/hard_cases.hpp"
#include "refract/metrics.hpp"
#include "stats.hpp"

namespace refract_bench {

namespace {

refract::hard_cases::Storage hc_storage(Storage s) {
  return s == Storage::f64 ? refract::hard_cases::Storage::float64
                           : refract::hard_cases::Storage::float32;
}

/// Rays with their exact refraction, in batches that share a pair of indices.
struct Sample {
  std::vector<refract::hard_cases::Family> families;
  std::vector<std::vector<std::vector<refract::exact::Refraction>>> exact;  // [family][batch]
};

Sample make_sample(std::vector<refract::hard_cases::Family> families) {
  Sample s;
  s.families = std::move(families);
  for (const refract::hard_cases::Family& f : s.families) {
    auto& per_batch = s.exact.emplace_back();
    // The generators round every index to the storage type, so the indices a float tier's kernel
    // receives (as float) are the ones the reference uses: one reference per storage serves
    // every tier of it (accuracy::run keys its cache the same way).
    for (const refract::hard_cases::Batch& b : f.batches)
      per_batch.push_back(refract::exact::refract_all(b.incident, b.normal, b.eta1, b.eta2));
  }
  return s;
}

/// One batch traced by the variant's kernel in its own layout (the stores rounding to half or
/// oct32 where the layout does), T read back widened to double, 3 values per ray.
std::vector<double> trace(refract::Engine& engine, const Variant& v,
                          const refract::hard_cases::Batch& batch,
                          std::vector<std::uint8_t>& status) {
  const std::size_t n = batch.incident.size();
  const std::size_t vec_bytes = refract::bytes_per_vector(v.layout, v.precision) * n;
  std::vector<std::byte> incident(vec_bytes), normal(vec_bytes), transmitted(vec_bytes),
      reflected(vec_bytes);
  status.assign(n, 0);
  for (std::size_t k = 0; k < n; ++k) {
    refract::store_vector(v.layout, v.precision, incident.data(), n, k, batch.incident[k]);
    refract::store_vector(v.layout, v.precision, normal.data(), n, k, batch.normal[k]);
  }
  // T, R and the status: the variant's kernel as throughput measures it.
  refract::HostBatch b;
  b.layout = v.layout;
  b.count = n;
  b.incident = vector_array<refract::ConstHostArray>(incident.data(), v.layout, v.precision, n);
  b.normal = vector_array<refract::ConstHostArray>(normal.data(), v.layout, v.precision, n);
  b.transmitted = vector_array<refract::HostArray>(transmitted.data(), v.layout, v.precision, n);
  b.reflected = vector_array<refract::HostArray>(reflected.data(), v.layout, v.precision, n);
  b.status = status;
  engine.trace(b, batch.eta1, batch.eta2, {}, v.trace_options());

  std::vector<double> t_xyz(3 * n);
  for (std::size_t k = 0; k < n; ++k) {
    refract::Vec3<double> t = refract::load_vector(v.layout, v.precision, transmitted.data(), n, k);
    t_xyz[3 * k] = t.x;
    t_xyz[3 * k + 1] = t.y;
    t_xyz[3 * k + 2] = t.z;
  }
  return t_xyz;
}

refract::metrics::StatsConfig stats_config(Storage storage) {
  refract::metrics::StatsConfig config;
  config.epsilon = refract::hard_cases::unit_roundoff(hc_storage(storage));
  config.tir_band = 64 * config.epsilon;
  return config;
}

}  // namespace

struct AccuracyProbe::Impl {
  refract::Engine& engine;
  const Options& options;
  // One standard workload and one set of hard families per storage type, each with its exact
  // reference, shared by every variant of that storage: the reference (MPFR, ~4 us a ray) is
  // the expensive part, the kernels are not.
  std::map<Storage, Sample> standard, hard;
  AccuracyCost cost;

  const Sample& standard_for(Storage s) {
    auto it = standard.find(s);
    if (it != standard.end()) return it->second;
    std::vector<refract::hard_cases::Family> f;
    f.push_back(refract::hard_cases::standard_workload(std::size_t{1} << options.accuracy_log2,
                                                       options.seed, hc_storage(s)));
    Sample sample;
    cost.standard_exact_s += time_once([&] { sample = make_sample(std::move(f)); });
    return standard.emplace(s, std::move(sample)).first->second;
  }
  const Sample& hard_for(Storage s) {
    auto it = hard.find(s);
    if (it != hard.end()) return it->second;
    Sample sample;
    cost.hard_exact_s += time_once([&] {
      sample = make_sample(refract::hard_cases::all_families(
          static_cast<std::size_t>(options.hard_case_rays), options.seed, hc_storage(s)));
    });
    std::size_t rays = 0;
    for (const auto& f : sample.families) rays += f.ray_count();
    cost.hard_rays_per_storage = rays;
    return hard.emplace(s, std::move(sample)).first->second;
  }
};

AccuracyProbe::AccuracyProbe(refract::Engine& engine, const Options& options)
    : impl_(std::make_unique<Impl>(Impl{engine, options, {}, {}, {}})) {}
AccuracyProbe::~AccuracyProbe() = default;
const AccuracyCost& AccuracyProbe::cost() const {
  return impl_->cost;
}

AccuracyResult AccuracyProbe::measure(const Variant& v) {
  const Storage storage = v.storage();
  const refract::metrics::StatsConfig config = stats_config(storage);
  AccuracyResult r;

  const Sample& s = impl_->standard_for(storage);
  const auto start = Clock::now();
  const refract::hard_cases::Batch& batch = s.families.at(0).batches.at(0);
  std::vector<std::uint8_t> status;
  const std::vector<double> t = trace(impl_->engine, v, batch, status);
  refract::metrics::BatchStats st = refract::metrics::evaluate(
      v.label(), t, status, batch.incident, batch.normal, s.exact.at(0).at(0), config);
  r.max_angle_error = st.max_angle_error_eps * config.epsilon;
  r.max_angle_error_eps = st.max_angle_error_eps;
  r.mean_angle_error_eps = st.mean_angle_error_eps();
  r.max_conditioned_error = st.max_conditioned_error;
  r.clean = st.clean();
  r.rays = batch.incident.size();
  r.summary = refract::metrics::summary(st);
  impl_->cost.standard_s += seconds_since(start);
  if (impl_->options.hard_case_rays <= 0) return r;

  const Sample& h = impl_->hard_for(storage);
  const auto hard_start = Clock::now();
  r.hard_measured = true;
  r.hard_conditioned_bound = refract::accuracy::conditioned_bound({v.method, v.form, v.precision});
  for (std::size_t fi = 0; fi < h.families.size(); ++fi) {
    const refract::hard_cases::Family& family = h.families[fi];
    // The textbook forms assume unit I and N (Whitted's: N): such families are outside them.
    if (!refract::accuracy::in_contract({v.method, v.form, v.precision}, family.name)) continue;
    refract::metrics::BatchStats fs;
    fs.label = family.name;
    fs.epsilon = config.epsilon;
    fs.tir_band = config.tir_band;
    for (std::size_t bi = 0; bi < family.batches.size(); ++bi) {
      const refract::hard_cases::Batch& b = family.batches[bi];
      std::vector<double> tb;
      try {
        tb = trace(impl_->engine, v, b, status);
      } catch (const refract::ArgumentError&) {
        // float-fast refuses ratios it could not classify under -cl-finite-math-only.
        r.hard_refused += (r.hard_refused.empty() ? "" : "; ") + b.label;
        continue;
      }
      refract::metrics::merge(fs, refract::metrics::evaluate(family.name, tb, status, b.incident,
                                                             b.normal, h.exact[fi][bi], config));
    }
    r.hard_rays += fs.count;
    r.hard_nan += fs.nan_count;
    r.hard_tir_misclassified += fs.tir_misclassified;
    r.hard_side_errors += fs.side_errors - fs.side_errors_near_tangent;
    if (fs.max_conditioned_error > r.hard_max_conditioned_error || r.hard_worst_family.empty()) {
      r.hard_max_conditioned_error = fs.max_conditioned_error;
      r.hard_worst_family = family.name;
    }
  }
  r.hard_seconds = seconds_since(hard_start);
  impl_->cost.hard_s += r.hard_seconds;
  return r;
}

void add_accuracy_fields(Record& r, const std::optional<AccuracyResult>& a) {
  r["max_angle_error"] = a ? Record(a->max_angle_error) : Record();
  r["max_angle_error_eps"] = a ? Record(a->max_angle_error_eps) : Record();
  r["mean_angle_error_eps"] = a ? Record(a->mean_angle_error_eps) : Record();
  r["max_conditioned_error"] = a ? Record(a->max_conditioned_error) : Record();
  r["accuracy_clean"] = a ? Record(a->clean) : Record();
  r["accuracy_rays"] = a ? Record(a->rays) : Record();
  const bool hard = a && a->hard_measured;
  r["hard_max_conditioned_error"] = hard ? Record(a->hard_max_conditioned_error) : Record();
  r["hard_worst_family"] = hard ? Record(a->hard_worst_family) : Record();
  r["hard_conditioned_bound"] = hard ? Record(a->hard_conditioned_bound) : Record();
  r["hard_rays"] = hard ? Record(a->hard_rays) : Record();
  r["hard_nan_count"] = hard ? Record(a->hard_nan) : Record();
  r["hard_tir_misclassified"] = hard ? Record(a->hard_tir_misclassified) : Record();
  r["hard_side_errors"] = hard ? Record(a->hard_side_errors) : Record();
  r["hard_refused"] = hard ? Record(a->hard_refused) : Record();
}

}  // namespace refract_bench
