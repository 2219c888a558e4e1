#include "report.hpp"

#include <algorithm>
#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace refract_bench {

namespace {

std::string csv_cell(const Record& value) {
  if (value.is_null()) return "";
  if (value.is_string()) {
    const std::string& s = value.get_ref<const std::string&>();
    if (s.find_first_of(",\"\n") == std::string::npos) return s;
    std::string quoted = "\"";
    for (char c : s) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
    return quoted + "\"";
  }
  if (value.is_number_float()) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", value.get<double>());
    return buf;
  }
  std::string text = value.dump();
  if (value.is_structured()) return csv_cell(Record(text));
  return text;
}

}  // namespace

std::string Report::json_text() const {
  Record doc;
  doc["meta"] = meta_;
  doc["records"] = records_;
  return doc.dump(1) + '\n';
}

std::string Report::csv_text() const {
  std::vector<std::string> columns;
  for (const Record& r : records_)
    for (auto it = r.begin(); it != r.end(); ++it)
      if (std::find(columns.begin(), columns.end(), it.key()) == columns.end())
        columns.push_back(it.key());
  std::ostringstream out;
  for (std::size_t c = 0; c < columns.size(); ++c) out << (c ? "," : "") << columns[c];
  out << '\n';
  for (const Record& r : records_) {
    for (std::size_t c = 0; c < columns.size(); ++c) {
      auto it = r.find(columns[c]);
      out << (c ? "," : "") << (it == r.end() ? std::string() : csv_cell(*it));
    }
    out << '\n';
  }
  return out.str();
}

Record throughput_record_skeleton(const std::string& kind) {
  Record r;
  r["kind"] = kind;
  for (const char* key : {"name", "method", "form", "precision", "layout", "rays_per_item",
                          "n_rays", "bytes_per_ray", "kernel_s", "end_to_end_s", "mrays_per_s",
                          "gbytes_per_s", "roofline_fraction", "max_angle_error"})
    r[key] = nullptr;
  return r;
}

void put_summary(Record& record, std::string_view prefix, const Summary& s) {
  const std::string p(prefix);
  record[p + "_s"] = s.median;
  record[p + "_min_s"] = s.min;
  record[p + "_max_s"] = s.max;
}

}  // namespace refract_bench
