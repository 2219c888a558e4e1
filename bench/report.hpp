// refract-bench: the records every measurement produces, and their JSON and CSV forms.
// A record is a flat JSON object; `kind` says what it measures: "kernel" (a variant at one size:
// kernel-only and end-to-end), "peer" (a C++ loop a user would write instead), "roofline",
// "launch", "build". Fields that do not apply or were not measured are null.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "stats.hpp"

namespace refract_bench {

using Record = nlohmann::ordered_json;

class Report {
 public:
  void add(Record record) { records_.push_back(std::move(record)); }
  const std::vector<Record>& records() const { return records_; }
  std::vector<Record>& records() { return records_; }
  /// Run-wide facts (device, command line, roofline, ...), written with the records.
  Record& meta() { return meta_; }

  /// {"meta": {...}, "records": [...]}, the text of --json FILE.
  std::string json_text() const;
  /// One row per record; the columns are the union of all records' fields, in first-seen order:
  /// the text of --csv FILE.
  std::string csv_text() const;

 private:
  Record meta_ = Record::object();
  std::vector<Record> records_;
};

/// The fields every kernel-or-peer record has (null when not applicable), in a fixed order, so a
/// JSON reader can rely on their presence: method, form, precision, layout, rays_per_item,
/// n_rays, kernel_s, end_to_end_s, mrays_per_s, gbytes_per_s, roofline_fraction,
/// max_angle_error.
Record throughput_record_skeleton(const std::string& kind);

/// A timing's median, fastest and slowest sample in seconds, as PREFIX_s, PREFIX_min_s and
/// PREFIX_max_s ("end_to_end_s", ...): every record names its timings this way.
void put_summary(Record& record, std::string_view prefix, const Summary& s);

}  // namespace refract_bench
