#include "cablerobot/simulation/csv.hpp"

#include <stdexcept>

#include "cablerobot/model/text_file.hpp"

namespace cablerobot {

std::string csv_field(const std::string& text) {
  if (text.find_first_of(",\"\r\n") == std::string::npos) return text;
  std::string out = "\"";
  for (char c : text) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

void write_csv_table(const std::string& path, const std::vector<std::string>& columns,
                     const Eigen::Ref<const Eigen::MatrixXd>& table) {
  if (static_cast<std::size_t>(table.cols()) != columns.size()) {
    throw std::invalid_argument("write_csv_table fails: the table has " +
                                std::to_string(table.cols()) + " columns, the header " +
                                std::to_string(columns.size()));
  }
  AtomicFile out(path, "write_csv_table");
  std::FILE* file = out.stream();
  for (std::size_t i = 0; i < columns.size(); ++i) {
    std::fputs(i ? "," : "", file);
    std::fputs(csv_field(columns[i]).c_str(), file);
  }
  std::fputc('\n', file);
  for (Eigen::Index row = 0; row < table.rows(); ++row) {
    for (Eigen::Index col = 0; col < table.cols(); ++col)
      std::fprintf(file, "%s%.17g", col ? "," : "", table(row, col));
    std::fputc('\n', file);
  }
  out.commit();
}

}  // namespace cablerobot
