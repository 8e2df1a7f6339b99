#include "core/common/options.h"

#include <charconv>
#include <cmath>
#include <cstdint>

#include "core/common/error.h"

namespace cac {
namespace {

std::string trim(const std::string &s) {
    size_t b = 0, e = s.size();
    while (b < e && (s[b] == ' ' || s[b] == '\t' || s[b] == '\n')) ++b;
    while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t' || s[e - 1] == '\n')) --e;
    return s.substr(b, e - b);
}

// from_chars/to_chars rather than strtod/printf: those follow the host's locale, and a host
// with a comma decimal point must still be able to write "alpha0=0.1".
bool parse_double(const std::string &s, double *out) {
    if (s.empty()) return false;
    const char *b = s.data(), *e = s.data() + s.size();
    if (*b == '+') ++b;
    double v = 0;
    const auto r = std::from_chars(b, e, v);
    if (r.ec != std::errc() || r.ptr != e || !std::isfinite(v)) return false;
    *out = v;
    return true;
}

bool parse_int(const std::string &s, int64_t *out) {
    if (s.empty()) return false;
    const char *b = s.data(), *e = s.data() + s.size();
    if (*b == '+') ++b;
    int64_t v = 0;
    const auto r = std::from_chars(b, e, v);
    if (r.ec != std::errc() || r.ptr != e) return false;
    *out = v;
    return true;
}

// Splits by hand: std::getline drops an empty last item, and "64," must be an error.
std::vector<std::string> split_commas(const std::string &s) {
    std::vector<std::string> items(1);
    for (char ch : s) {
        if (ch == ',')
            items.emplace_back();
        else
            items.back() += ch;
    }
    return items;
}

}  // namespace

std::string format_double(double v) {
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);  // shortest round-trip form
    return std::string(buf, r.ptr);
}

Options::Options(const char *text, const char *what) : what_(what) {
    if (text == nullptr) return;
    std::string s(text);
    size_t pos = 0;
    while (pos <= s.size()) {
        size_t semi = s.find(';', pos);
        if (semi == std::string::npos) semi = s.size();
        const std::string pair = trim(s.substr(pos, semi - pos));
        pos = semi + 1;
        if (pair.empty()) continue;
        const size_t eq = pair.find('=');
        if (eq == std::string::npos)
            fail(CAC_ERR_INVALID_ARG, what_ + ": '" + pair + "' is not of the form key=value");
        const std::string key = trim(pair.substr(0, eq));
        const std::string value = trim(pair.substr(eq + 1));
        if (key.empty()) fail(CAC_ERR_INVALID_ARG, what_ + ": empty key in '" + pair + "'");
        if (values_.count(key))
            fail(CAC_ERR_INVALID_ARG, what_ + ": key '" + key + "' is repeated");
        values_[key] = value;
        used_[key] = false;
    }
}

std::vector<std::string> Options::keys() const {
    std::vector<std::string> k;
    for (const auto &kv : values_) k.push_back(kv.first);
    return k;
}

std::string Options::merged(const std::string &base, const char *overrides) {
    Options b(base.c_str()), o(overrides);
    for (const auto &kv : o.values_) b.values_[kv.first] = kv.second;
    std::string text;
    for (const auto &kv : b.values_) {
        if (!text.empty()) text += ';';
        text += kv.first + '=' + kv.second;
    }
    return text;
}

const std::string *Options::lookup(const std::string &key) {
    auto it = values_.find(key);
    if (it == values_.end()) return nullptr;
    used_[key] = true;
    return &it->second;
}

void Options::record(const std::string &key, const std::string &value) {
    if (!canonical_.empty()) canonical_ += ';';
    canonical_ += key + '=' + value;
}

void Options::bad_value(const std::string &key, const std::string &why) const {
    fail(CAC_ERR_INVALID_ARG, what_ + ": key '" + key + "': " + why);
}

double Options::get_double(const std::string &key, double def, double lo, double hi) {
    double v = def;
    if (const std::string *s = lookup(key)) {
        if (!parse_double(*s, &v)) bad_value(key, "'" + *s + "' is not a finite number");
        if (v < lo || v > hi)
            bad_value(key,
                      *s + " is outside [" + format_double(lo) + ", " + format_double(hi) + "]");
    }
    record(key, format_double(v));
    return v;
}

double Options::get_positive(const std::string &key, double def, double hi) {
    const double v = get_double(key, def, 0.0, hi);
    if (!(v > 0)) bad_value(key, "must be > 0, got " + format_double(v));
    return v;
}

int64_t Options::get_int(const std::string &key, int64_t def, int64_t lo, int64_t hi) {
    int64_t v = def;
    if (const std::string *s = lookup(key)) {
        if (!parse_int(*s, &v)) bad_value(key, "'" + *s + "' is not an integer");
        if (v < lo || v > hi)
            bad_value(key,
                      *s + " is outside [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    }
    record(key, std::to_string(v));
    return v;
}

bool Options::get_bool(const std::string &key, bool def) {
    bool v = def;
    if (const std::string *s = lookup(key)) {
        if (*s == "1" || *s == "true")
            v = true;
        else if (*s == "0" || *s == "false")
            v = false;
        else
            bad_value(key, "'" + *s + "' is not 0, 1, true or false");
    }
    record(key, v ? "1" : "0");
    return v;
}

std::string Options::get_string(const std::string &key, const std::string &def) {
    std::string v = def;
    if (const std::string *s = lookup(key)) v = *s;
    record(key, v);
    return v;
}

// The list getters: parse every comma-separated item with `parse` (a number of type T), check
// its range and the count, and record the effective list. An empty list is not recorded, so
// an unset optional list stays out of the canonical text.
template <class T, class Parse, class Format>
std::vector<T> Options::get_list(const std::string &key, const std::vector<T> &def, int min_count,
                                 int max_count, T lo, T hi, const char *kind, Parse parse,
                                 Format format) {
    std::vector<T> v = def;
    if (const std::string *s = lookup(key)) {
        v.clear();
        for (const std::string &item : split_commas(*s)) {
            T x;
            if (!parse(trim(item), &x)) bad_value(key, "'" + *s + "' is not a list of " + kind);
            if (x < lo || x > hi)
                bad_value(key, "entry " + format(x) + " is outside [" + format(lo) + ", " +
                                   format(hi) + "]");
            v.push_back(x);
        }
        if (int(v.size()) < min_count || int(v.size()) > max_count)
            bad_value(key, "needs " + std::to_string(min_count) + " to " +
                               std::to_string(max_count) + " entries");
    }
    std::string text;
    for (size_t i = 0; i < v.size(); ++i) text += (i ? "," : "") + format(v[i]);
    if (!v.empty()) record(key, text);
    return v;
}

std::vector<int> Options::get_int_list(const std::string &key, const std::vector<int> &def,
                                       int min_count, int max_count, int lo, int hi) {
    auto parse = [](const std::string &s, int *out) {
        int64_t x;
        if (!parse_int(s, &x) || x < INT32_MIN || x > INT32_MAX) return false;
        *out = int(x);
        return true;
    };
    auto format = [](int x) { return std::to_string(x); };
    return get_list<int>(key, def, min_count, max_count, lo, hi, "integers", parse, format);
}

std::vector<double> Options::get_double_list(const std::string &key, const std::vector<double> &def,
                                             int min_count, int max_count, double lo, double hi) {
    return get_list<double>(key, def, min_count, max_count, lo, hi, "numbers", parse_double,
                            format_double);
}

void Options::finish() const {
    for (const auto &kv : used_)
        if (!kv.second) fail(CAC_ERR_INVALID_ARG, what_ + ": unknown key '" + kv.first + "'");
}

}  // namespace cac
