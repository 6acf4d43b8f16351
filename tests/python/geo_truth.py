"""Independent truth for the field and gravity: PyPI's pygeomag (WMM2025) and Somigliana's
normal gravity written here, not taken from GeographicLib."""
import math

from pygeomag import GeoMag

_MODEL = None


def normal_gravity(lat_deg, h_m):
    """WGS84 normal gravity: Somigliana's closed formula and the standard second-order height
    correction (NIMA TR8350.2, eq. 4-1 and 4-3)."""
    a, f, m = 6378137.0, 1 / 298.257223563, 0.00344978650684
    s2 = math.sin(math.radians(lat_deg)) ** 2
    g0 = 9.7803253359 * (1 + 0.00193185265241 * s2) / math.sqrt(1 - 0.00669437999013 * s2)
    return g0 * (1 - 2 / a * (1 + f + m - 2 * f * s2) * h_m + 3 / a ** 2 * h_m ** 2)


def wmm():
    global _MODEL
    if _MODEL is None:
        _MODEL = GeoMag(coefficients_file="wmm/WMM_2025.COF")
    return _MODEL


def field_ned_nT(lat, lon, alt_m, year):
    r = wmm().calculate(glat=lat, glon=lon if lon <= 180 else lon - 360, alt=alt_m / 1000.0, time=year)
    return r.x, r.y, r.z
