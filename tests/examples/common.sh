# Shared by the example tests (sourced): failure reporting and a fresh work folder.

fail() {
    echo "FAIL: $*" >&2
    exit 1
}

# Empties and enters the folder $1.
enter_fresh_dir() {
    rm -rf "$1"
    mkdir -p "$1"
    cd "$1"
}
