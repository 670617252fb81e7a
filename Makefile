# kps — build, run the main job, test.
#   make deploy   deploy a bundled design through the C API (examples_c/deploy.c)
#   make test     every test: Rust unit/integration, C harness (gcc), Python ctypes; installs
#                 the Debian packages the tests need when missing (tools/test-deps.sh)
#   make header   regenerate include/kps.h from src/ffi with cbindgen
#   make install  install into PREFIX (default /usr/local; DESTDIR honoured): the shared library
#                 with its soname links, the static library, the header, kps.pc and the CMake
#                 package kps::kps (see docs/INSTALL.md); `make uninstall` removes it again
#   make docs     regenerate docs/API.md from include/kps.h (docs/gen_api.py)
#   make examples build the C examples (deploy, plugin_host, modes) into $(OUT)
#   make modes    write the dominant design-space modes of disk-cross (OBJ + PNG) to $(OUT)/modes
#   make inverse  drag a corner of the square frame up by 10 mm (inverse design) into $(OUT)/inverse
CARGO   ?= cargo
CC      ?= gcc
DESIGN  ?= designs/square-frame.json
OUT     ?= build
LIBDIR  := $(CURDIR)/target/release
VERSION := $(shell sed -n 's/^version = "\(.*\)"/\1/p' Cargo.toml | head -n1)

.PHONY: all lib pc deploy test header clean install uninstall docs docs-check examples modes inverse python-test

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

$(OUT)/deploy: examples_c/deploy.c examples_c/render.h include/kps.h lib
	@mkdir -p $(OUT)
	$(CC) -std=c11 -O2 -Wall -Wextra -Werror -Iinclude $< -L$(LIBDIR) -lkps -lm -Wl,-rpath,$(LIBDIR) -o $@

deploy: $(OUT)/deploy
	./$(OUT)/deploy $(DESIGN) $(OUT)

test:
	@bash tools/test-deps.sh
	$(CARGO) test --release

header:
	KPS_BLESS_HEADER=1 $(CARGO) test --release --test header

clean:
	rm -rf $(OUT)
	$(CARGO) clean

# --- install (issue 9) -------------------------------------------------------------------------
# Layout under PREFIX: lib/libkps.so.X.Y.Z + libkps.so.X (soname) + libkps.so (link-time name),
# lib/libkps.a, include/kps.h, lib/pkgconfig/kps.pc, lib/cmake/kps/kpsConfig*.cmake,
# share/doc/kps/*.md. The CMake package is relocatable (paths relative to its own location);
# kps.pc carries the absolute PREFIX.
PREFIX        ?= /usr/local
DESTDIR       ?=
PYTHON        ?= python3
VERSION_MAJOR := $(word 1,$(subst ., ,$(VERSION)))
VERSION_MINOR := $(word 2,$(subst ., ,$(VERSION)))
VERSION_PATCH := $(word 3,$(subst ., ,$(VERSION)))
INST_LIB      := $(DESTDIR)$(PREFIX)/lib
INST_INC      := $(DESTDIR)$(PREFIX)/include
INST_PC       := $(INST_LIB)/pkgconfig
INST_CMAKE    := $(INST_LIB)/cmake/kps
INST_DOC      := $(DESTDIR)$(PREFIX)/share/doc/kps
INST_SHARE    := $(DESTDIR)$(PREFIX)/share/kps
CMAKE_SUBST   := sed -e 's/@KPS_VERSION@/$(VERSION)/g' -e 's/@KPS_VERSION_MAJOR@/$(VERSION_MAJOR)/g' \
                     -e 's/@KPS_VERSION_MINOR@/$(VERSION_MINOR)/g' -e 's/@KPS_VERSION_PATCH@/$(VERSION_PATCH)/g'

install:
	@case "$(PREFIX)" in /*) ;; *) echo "make install: PREFIX must be an absolute path (got '$(PREFIX)')" >&2; exit 1;; esac
	$(CARGO) build --release --lib
	install -d $(INST_LIB) $(INST_INC) $(INST_PC) $(INST_CMAKE) $(INST_DOC)
	install -m 0755 $(LIBDIR)/libkps.so $(INST_LIB)/libkps.so.$(VERSION)
	ln -sfn libkps.so.$(VERSION) $(INST_LIB)/libkps.so.$(VERSION_MAJOR)
	ln -sfn libkps.so.$(VERSION_MAJOR) $(INST_LIB)/libkps.so
	install -m 0644 $(LIBDIR)/libkps.a $(INST_LIB)/libkps.a
	install -m 0644 include/kps.h $(INST_INC)/kps.h
	install -m 0644 include/kps.hpp $(INST_INC)/kps.hpp
	printf 'prefix=%s\nexec_prefix=$${prefix}\nlibdir=$${exec_prefix}/lib\nincludedir=$${prefix}/include\n\nName: kps\nDescription: Kirchhoff-Plateau Surfaces C API\nVersion: %s\nLibs: -L$${libdir} -lkps\nLibs.private: -lm -lpthread -ldl\nCflags: -I$${includedir}\n' \
		"$(PREFIX)" "$(VERSION)" > $(INST_PC)/kps.pc
	$(CMAKE_SUBST) cmake/kpsConfig.cmake.in > $(INST_CMAKE)/kpsConfig.cmake
	$(CMAKE_SUBST) cmake/kpsConfigVersion.cmake.in > $(INST_CMAKE)/kpsConfigVersion.cmake
	install -m 0644 docs/API.md docs/DESIGN.md docs/DESIGN_FORMAT.md docs/INSTALL.md $(INST_DOC)/
	install -d $(INST_SHARE)/designs $(INST_SHARE)/python
	install -m 0644 designs/*.json $(INST_SHARE)/designs/
	install -m 0644 python/kps.py $(INST_SHARE)/python/kps.py
	@echo "installed kps $(VERSION) into $(DESTDIR)$(PREFIX)"

uninstall:
	rm -f $(INST_LIB)/libkps.so.$(VERSION) $(INST_LIB)/libkps.so.$(VERSION_MAJOR) $(INST_LIB)/libkps.so \
	      $(INST_LIB)/libkps.a $(INST_INC)/kps.h $(INST_INC)/kps.hpp $(INST_PC)/kps.pc \
	      $(INST_CMAKE)/kpsConfig.cmake $(INST_CMAKE)/kpsConfigVersion.cmake \
	      $(INST_DOC)/API.md $(INST_DOC)/DESIGN.md $(INST_DOC)/DESIGN_FORMAT.md $(INST_DOC)/INSTALL.md
	rm -f $(INST_SHARE)/designs/*.json $(INST_SHARE)/python/kps.py
	-rmdir $(INST_CMAKE) $(INST_DOC) $(INST_SHARE)/designs $(INST_SHARE)/python $(INST_SHARE) 2>/dev/null

# docs/API.md is generated from the doc comments of include/kps.h (tests/packaging.rs checks it).
docs:
	$(PYTHON) docs/gen_api.py include/kps.h -o docs/API.md

docs-check:
	$(PYTHON) docs/gen_api.py include/kps.h --check docs/API.md

# The C examples: deploy (linked) and plugin_host (dlopen at run time, no link against libkps).
$(OUT)/plugin_host: examples_c/plugin_host.c include/kps.h
	@mkdir -p $(OUT)
	$(CC) -std=c11 -O2 -Wall -Wextra -Werror -Iinclude $< -ldl -o $@

# modes: the dominant design-space modes of a design as OBJ files and a PNG strip.
# (the program is $(OUT)/modes_explore: $(OUT)/modes is the output folder)
$(OUT)/modes_explore: examples_c/modes.c examples_c/render.h include/kps.h lib
	@mkdir -p $(OUT)
	$(CC) -std=c11 -O2 -Wall -Wextra -Werror -Iinclude $< -L$(LIBDIR) -lkps -lm -Wl,-rpath,$(LIBDIR) -o $@

modes: $(OUT)/modes_explore
	@mkdir -p $(OUT)/modes
	./$(OUT)/modes_explore designs/disk-cross.json $(OUT)/modes 4

# inverse_edit: drag a corner of the square frame up by 10 mm (target + result, OBJ + PNG).
$(OUT)/inverse_edit: examples_c/inverse_edit.c examples_c/render.h include/kps.h lib
	@mkdir -p $(OUT)
	$(CC) -std=c11 -O2 -Wall -Wextra -Werror -Iinclude $< -L$(LIBDIR) -lkps -lm -Wl,-rpath,$(LIBDIR) -o $@

inverse: $(OUT)/inverse_edit
	@mkdir -p $(OUT)/inverse
	./$(OUT)/inverse_edit designs/square-frame.json $(OUT)/inverse 10

examples: $(OUT)/deploy $(OUT)/plugin_host $(OUT)/modes_explore $(OUT)/inverse_edit

# The Python module's test suite alone (make test runs it through tests/packaging.rs).
python-test: lib
	KPS_LIB=$(LIBDIR)/libkps.so $(PYTHON) python/test_kps.py
