"""The energy audit: metering rule, bond residuals, block balances, group passivity, reports."""
