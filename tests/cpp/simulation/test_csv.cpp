// The CSV writer of sample tables (simulation/csv.hpp): RFC 4180 quoting of names (issue 9,
// item 6: a cable named "q1, left" gave 95 header fields and 91 data fields), atomic writes,
// and outputs that cannot be written (item 4).
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cablerobot/model/text_file.hpp"
#include "cablerobot/simulation/csv.hpp"
#include "temp_path.hpp"

namespace cablerobot {
namespace {

// An independent RFC 4180 reader of one record (fields may be quoted, "" inside quotes).
std::vector<std::string> parse_record(const std::string& line) {
  std::vector<std::string> fields(1);
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        fields.back() += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        fields.back() += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      fields.emplace_back();
    } else {
      fields.back() += c;
    }
  }
  return fields;
}

std::string read(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

TEST(Csv, FieldsAreQuotedAsRfc4180Says) {
  EXPECT_EQ(csv_field("tau[q1]"), "tau[q1]");
  EXPECT_EQ(csv_field("tau[q1, left]"), "\"tau[q1, left]\"");
  EXPECT_EQ(csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
  EXPECT_EQ(csv_field("two\nlines"), "\"two\nlines\"");
}

TEST(Csv, HeaderAndRowsHaveTheSameNumberOfFields) {
  const std::string path = unique_temp_path("test_csv.csv");
  const std::vector<std::string> columns{"t", "tension[q1, left]", "tension[\"q2\"]"};
  Eigen::MatrixXd table(2, 3);
  table << 0.0, 1.5, -2.0, 0.1, 1.0 / 3.0, 1e-300;
  write_csv_table(path, columns, table);
  std::istringstream text(read(path));
  std::string header, row;
  std::getline(text, header);
  EXPECT_EQ(parse_record(header), columns);
  std::getline(text, row);
  std::getline(text, row);
  const auto fields = parse_record(row);
  ASSERT_EQ(fields.size(), 3u);
  EXPECT_EQ(std::stod(fields[1]), 1.0 / 3.0);  // 17 digits read back exactly
  EXPECT_EQ(std::stod(fields[2]), 1e-300);
  std::remove(path.c_str());
  EXPECT_THROW(write_csv_table(path, {"t"}, table), std::invalid_argument);
}

TEST(Csv, OutputsThatCannotBeWrittenAreOutputErrors) {
  const Eigen::MatrixXd table = Eigen::MatrixXd::Zero(1, 1);
  auto message = [&](const std::string& path) {
    try {
      write_csv_table(path, {"t"}, table);
    } catch (const OutputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message("/nonexistent/dir/out.csv"),
            "write_csv_table fails: cannot write '/nonexistent/dir/out.csv' (directory "
            "'/nonexistent/dir': No such file or directory)");
  // A device is never replaced by a rename (and /dev/full is a full disk).
  EXPECT_EQ(
      message("/dev/full"),
      "write_csv_table fails: cannot write '/dev/full' (it exists and is not a regular file)");
  const std::string file = unique_temp_path("test_plain_file");
  { std::ofstream(file) << "x"; }
  EXPECT_NE(message(file + "/under.csv").find("not a directory"), std::string::npos)
      << message(file + "/under.csv");
  std::remove(file.c_str());
}

TEST(Csv, AFailedWriteLeavesTheOldFileAndNoTemporary) {
  const std::string dir = unique_temp_path("atomic");
  ::mkdir(dir.c_str(), 0755);
  const std::string path = dir + "/out.csv";
  { std::ofstream(path) << "old\n"; }
  try {
    AtomicFile out(path, "test");
    std::fputs("new, half written", out.stream());
    throw std::runtime_error("interrupted before commit");
  } catch (const std::runtime_error&) {
  }
  EXPECT_EQ(read(path), "old\n");
  std::remove(path.c_str());
  EXPECT_EQ(::rmdir(dir.c_str()), 0);  // empty: the temporary file was removed
}

}  // namespace
}  // namespace cablerobot
