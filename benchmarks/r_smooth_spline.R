# Reference fits with R's smooth.spline(all.knots = TRUE); base R only.
#
# Driven by benchmarks/reference_sets.py:  Rscript r_smooth_spline.R DIR
#
# Input (written by the Python driver; every number is a C99 hexadecimal float, "%a",
# so that nothing is lost in either direction):
#   DIR/sets.txt          one set name per line
#   DIR/<name>.csv        columns x, y, w (w is "NA" throughout for an unweighted set,
#                         which is then fitted with w = NULL, R's default)
#   DIR/<name>_grid.csv   column g: the points for predict(fit, g)
# Output, per set and per fit kind (gcv, cv, fixed):
#   DIR/<name>_<kind>.txt lines "key v1 v2 ..." (hex floats, "NA" for missing values);
#   the line "warning ..." holds R's warnings, if any, as plain text.
# Fits:  gcv   = smooth.spline(x, y, w, all.knots = TRUE)              (cv = FALSE)
#        cv    = smooth.spline(x, y, w, all.knots = TRUE, cv = TRUE)    (ordinary leave-one-out)
#        fixed = smooth.spline(x, y, w, all.knots = TRUE, lambda = 10 * gcv$lambda)

args <- commandArgs(trailingOnly = TRUE)
if (length(args) != 1L) stop("usage: Rscript r_smooth_spline.R DIR")
dir <- args[1L]

hex <- function(v) {
    v <- as.double(v)
    out <- sprintf("%a", v)
    out[is.na(v)] <- "NA"
    out
}
unhex <- function(s) {
    out <- rep(NA_real_, length(s))
    ok <- !is.na(s) & s != "NA"
    out[ok] <- as.numeric(s[ok])
    out
}

fit_quietly <- function(expr) {
    msgs <- character(0)
    value <- withCallingHandlers(
        tryCatch(expr, error = function(e) {
            msgs <<- c(msgs, paste("error:", conditionMessage(e)))
            NULL
        }),
        warning = function(w) {
            msgs <<- c(msgs, conditionMessage(w))
            invokeRestart("muffleWarning")
        }
    )
    list(fit = value, warnings = msgs)
}

write_fit <- function(res, grid, path) {
    con <- file(path, open = "w")
    on.exit(close(con))
    fit <- res$fit
    line <- function(key, v) writeLines(paste(c(key, hex(v)), collapse = " "), con)
    if (length(res$warnings)) {
        writeLines(paste("warning", gsub("[\r\n]+", " ", paste(res$warnings, collapse = " | "))),
                   con)
    }
    if (is.null(fit)) return(invisible())
    line("lambda", fit$lambda)
    line("spar", fit$spar)
    line("ratio", fit$ratio)
    line("df", fit$df)
    line("crit", fit$crit)
    line("cv_crit", fit$cv.crit)
    line("pen_crit", fit$pen.crit)
    line("iterations", fit$iparms[["iter"]])
    line("ier", fit$iparms[["errorI"]])
    line("x", fit$x)
    line("w", fit$w)
    line("yin", fit$yin)
    line("y", fit$y)
    line("lev", fit$lev)
    line("range", fit$fit$range)
    line("pred", predict(fit, grid)$y)
}

sets <- readLines(file.path(dir, "sets.txt"))
for (name in sets) {
    d <- read.csv(file.path(dir, paste0(name, ".csv")), colClasses = "character")
    x <- unhex(d$x)
    y <- unhex(d$y)
    w <- unhex(d$w)
    if (all(is.na(w))) w <- NULL
    grid <- unhex(read.csv(file.path(dir, paste0(name, "_grid.csv")), colClasses = "character")$g)

    gcv <- fit_quietly(smooth.spline(x, y, w, all.knots = TRUE))
    cv <- fit_quietly(smooth.spline(x, y, w, all.knots = TRUE, cv = TRUE))
    fixed <- if (is.null(gcv$fit)) list(fit = NULL, warnings = "error: no GCV fit") else
        fit_quietly(smooth.spline(x, y, w, all.knots = TRUE, lambda = 10 * gcv$fit$lambda))

    write_fit(gcv, grid, file.path(dir, paste0(name, "_gcv.txt")))
    write_fit(cv, grid, file.path(dir, paste0(name, "_cv.txt")))
    write_fit(fixed, grid, file.path(dir, paste0(name, "_fixed.txt")))
    # echo the parsed input back, so that the driver can check the exchange was exact
    writeLines(c(paste(c("x", hex(x)), collapse = " "), paste(c("y", hex(y)), collapse = " ")),
               file.path(dir, paste0(name, "_echo.txt")))
}
writeLines(R.version.string, file.path(dir, "r_version.txt"))
