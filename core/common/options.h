// The `key=value;key=value` option texts of the C API. Each consumer asks for the keys it
// knows, with a default and a range; finish() then rejects any key nobody asked for, so a
// typo is an error that names the key instead of a silently ignored setting.
#ifndef CAC_CORE_OPTIONS_H
#define CAC_CORE_OPTIONS_H

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace cac {

class Options {
  public:
    // Parses the text (NULL or "" = empty); throws Error(CAC_ERR_INVALID_ARG) on a malformed
    // pair or a repeated key. `what` names the argument in messages ("options").
    explicit Options(const char *text, const char *what = "options");

    double get_double(const std::string &key, double def, double lo, double hi);
    // A double in (0, hi]: masses, lengths, time steps, where 0 would divide by zero.
    double get_positive(const std::string &key, double def, double hi);
    int64_t get_int(const std::string &key, int64_t def, int64_t lo, int64_t hi);
    bool get_bool(const std::string &key, bool def);
    std::string get_string(const std::string &key, const std::string &def);
    // Comma-separated positive integers, e.g. "256,256".
    std::vector<int> get_int_list(const std::string &key, const std::vector<int> &def,
                                  int min_count, int max_count, int lo, int hi);
    // Comma-separated finite numbers in [lo, hi], e.g. "1,1,10,1".
    std::vector<double> get_double_list(const std::string &key, const std::vector<double> &def,
                                        int min_count, int max_count, double lo, double hi);
    bool has(const std::string &key) const { return values_.count(key) != 0; }

    // Throws Error(CAC_ERR_INVALID_ARG) naming the first key that no getter asked for.
    void finish() const;

    // Canonical text of every key asked for, with its effective value (for checkpoints).
    const std::string &canonical() const { return canonical_; }
    // The keys given in the text, in sorted order (whether read yet or not).
    std::vector<std::string> keys() const;
    // `base` with every pair of `overrides` replacing the pair of the same key (or added):
    // how a setting is changed on an object whose options text is `base`. Throws like the
    // constructor on a malformed pair in either text.
    static std::string merged(const std::string &base, const char *overrides);

  private:
    const std::string *lookup(const std::string &key);
    void record(const std::string &key, const std::string &value);
    [[noreturn]] void bad_value(const std::string &key, const std::string &why) const;
    template <class T, class Parse, class Format>
    std::vector<T> get_list(const std::string &key, const std::vector<T> &def, int min_count,
                            int max_count, T lo, T hi, const char *kind, Parse parse,
                            Format format);

    std::string what_;
    std::map<std::string, std::string> values_;
    std::map<std::string, bool> used_;
    std::string canonical_;
};

// Shortest text that parses back to exactly the same double.
std::string format_double(double v);

}  // namespace cac

#endif
