# examples/embed against an installed libdtsim through pkg-config:
#   make [PKG_CONFIG_PATH=PREFIX/lib/pkgconfig] && ./embed
# The library's directory goes into the program's run path (no LD_LIBRARY_PATH).
PKG_CONFIG ?= pkg-config
CFLAGS ?= -O2 -Wall -Wextra
DTSIM_CFLAGS := $(shell $(PKG_CONFIG) --cflags dtsim)
DTSIM_LIBS := $(shell $(PKG_CONFIG) --libs dtsim)
DTSIM_LIBDIR := $(shell $(PKG_CONFIG) --variable=libdir dtsim)

embed: embed.c
	$(CC) -std=c11 $(CFLAGS) $(DTSIM_CFLAGS) -o $@ $< $(DTSIM_LIBS) -lm -Wl,-rpath,$(DTSIM_LIBDIR)

clean:
	rm -f embed

.PHONY: clean
