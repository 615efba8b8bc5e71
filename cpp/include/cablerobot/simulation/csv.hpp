// The CSV layout of sample tables, defined once: cablerobot-run writes it through
// write_samples_csv and Python's SimulationResult.save_csv through the binding of
// write_csv_table, so both produce the same bytes for the same table.
//
// Format (RFC 4180): one header row of column names, then one row per sample, values with
// 17 significant digits ("%.17g", enough to read back every double exactly), "\n" line ends.
// A name that contains a comma, a double quote, a CR or an LF (a cable named "q1, left")
// is written between double quotes with its quotes doubled; other names are written as they are.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace cablerobot {

/// One CSV field as RFC 4180 writes it: quoted when it holds , " CR or LF.
std::string csv_field(const std::string& text);

/// Writes `columns` as the header and `table` (rows x columns.size()) atomically to `path`.
/// @throws std::invalid_argument if the table's width differs from the number of columns.
/// @throws OutputError (model/text_file.hpp) if the file cannot be written.
void write_csv_table(const std::string& path, const std::vector<std::string>& columns,
                     const Eigen::Ref<const Eigen::MatrixXd>& table);

}  // namespace cablerobot
