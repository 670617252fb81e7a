# kps — build, run the main job, test.
#   make deploy   deploy a bundled design through the C API (examples_c/deploy.c)
#   make test     every test: Rust unit/integration, C harness (gcc), Python ctypes
#   make header   regenerate include/kps.h from src/ffi with cbindgen
CARGO   ?= cargo
CC      ?= gcc
DESIGN  ?= designs/square-frame.json
OUT     ?= build
LIBDIR  := $(CURDIR)/target/release
VERSION := $(shell sed -n 's/^version = "\(.*\)"/\1/p' Cargo.toml | head -n1)

.PHONY: all lib pc deploy test header clean

all: lib pc

# The soname is libkps.so.MAJOR: provide that name next to cargo's libkps.so.
lib:
	$(CARGO) build --release
	@ln -sf libkps.so $(LIBDIR)/libkps.so.$(firstword $(subst ., ,$(VERSION)))

# pkg-config file for the in-tree build (the install issue adds an installed variant).
pc: lib
	@printf 'prefix=%s\nlibdir=%s\nincludedir=%s\n\nName: kps\nDescription: Kirchhoff-Plateau Surfaces C API\nVersion: %s\nLibs: -L$${libdir} -lkps\nLibs.private: -lm -lpthread -ldl\nCflags: -I$${includedir}\n' \
		"$(CURDIR)" "$(LIBDIR)" "$(CURDIR)/include" "$(VERSION)" > $(LIBDIR)/kps.pc
	@echo "wrote $(LIBDIR)/kps.pc"

$(OUT)/deploy: examples_c/deploy.c include/kps.h lib
	@mkdir -p $(OUT)
	$(CC) -std=c11 -O2 -Wall -Wextra -Werror -Iinclude $< -L$(LIBDIR) -lkps -Wl,-rpath,$(LIBDIR) -o $@

deploy: $(OUT)/deploy
	./$(OUT)/deploy $(DESIGN) $(OUT)

test:
	$(CARGO) test --release

header:
	KPS_BLESS_HEADER=1 $(CARGO) test --release --test header

clean:
	rm -rf $(OUT)
	$(CARGO) clean
