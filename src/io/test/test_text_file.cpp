#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <evmocap/io/text_file.hpp>
#include <filesystem>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace evmocap::io {
namespace {

std::string printed(double value, int decimals) {
  char text[512];
  std::snprintf(text, sizeof text, "%.*f", decimals, value);
  return text;
}

TEST(TextFileWriter, WriteFixedGivesPrintfsTextForEveryKindOfValue) {
  std::vector<double> values = {0.0,
                                -0.0,
                                0.5,
                                1.5,
                                2.5,
                                0.125,
                                0.00005,
                                -0.00005,
                                1e-300,
                                123456.0000005,
                                0.1 + 0.2,
                                1e39,
                                -1e39,
                                1e41,
                                1.7976931348623157e308,
                                std::numeric_limits<double>::denorm_min(),
                                std::numeric_limits<double>::infinity(),
                                -std::numeric_limits<double>::infinity(),
                                std::numeric_limits<double>::quiet_NaN()};
  std::mt19937_64 random(3);
  std::uniform_real_distribution<double> mantissa(-1.0, 1.0);
  std::uniform_int_distribution<int> exponent(-12, 12);
  for (int k = 0; k < 20000; ++k)
    values.push_back(std::ldexp(mantissa(random), 4 * exponent(random)));
  // Halves at the last kept digit: printf rounds the exact binary value, so must this.
  for (int k = 0; k < 2000; ++k) values.push_back((k + 0.5) * 1e-4);
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / "evmocap_test_write_fixed.txt";
  std::string expected;
  {
    TextFileWriter writer(path);
    for (const double value : values)
      for (const int decimals : {0, 3, 4, 6, 9}) {
        writer.write_fixed(value, decimals);
        writer.write(" ");
        expected += printed(value, decimals) + " ";
      }
    writer.write_integer(-9223372036854775807LL - 1);
    writer.write_integer(0);
    writer.write_integer(42);
    expected += "-9223372036854775808042";
    writer.close();
  }
  const std::string written = read_text_file(path);
  std::filesystem::remove(path);
  ASSERT_EQ(written.size(), expected.size());
  EXPECT_TRUE(written == expected);
  // The first difference, if any, for the failure message.
  for (std::size_t i = 0; i < written.size(); ++i)
    if (written[i] != expected[i]) {
      ADD_FAILURE() << "first difference at byte " << i << ": "
                    << written.substr(i > 40 ? i - 40 : 0, 80) << " vs "
                    << expected.substr(i > 40 ? i - 40 : 0, 80);
      break;
    }
}

}  // namespace
}  // namespace evmocap::io
